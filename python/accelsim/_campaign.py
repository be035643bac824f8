"""Monte Carlo campaigns (filled in below)."""
MonteCarloResult = compare = merge = montecarlo = montecarlo_shard = None
