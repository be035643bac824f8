"""The source paper's Fig. 4 and an Allan deviation plot, from Python.

    pip install ./python matplotlib
    python3 examples/python/fig4_and_allan.py          # writes fig4.png and allan.png

Fig. 4 (S. Gurynenko's model of the ADXL335 lying level at Kyiv, 10 s at 100 Hz): per axis,
the typical part through the paper's ideal chain (accelsim's datasheet convention) and the
paper's listed coefficients through its eq. (3), beside the values the paper reports (0.22,
0.22, 1.415 g; docs/PAPER-REPRODUCTION.md §4 explains why eq. (3) does not give them). The
same traces as `accelsim reproduce` draws (reproduce-out/fig4-*.png): same seed, same bits.

Allan: one hour of a seeded ADXL355 at 100 Hz through its whole chain, the overlapping
ADEV of each axis with its confidence band and the fitted white / instability / random-walk
model.
"""

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import accelsim  # noqa: E402

G0 = 9.80665  # m/s² per g
PAPER_REPORTED_G = (0.22, 0.22, 1.415)  # the paper's Fig. 4 / Table 1 model outputs


def fig4(path="fig4.png"):
    # `accelsim reproduce`'s two runs: ideal chain, 10 s at 100 Hz, seed 1, level at Kyiv.
    ours = accelsim.simulate(accelsim.Part("ADXL335", instance="typical"), duration=10, rate=100,
                             seed=1, ideal=True)
    paper = accelsim.simulate(accelsim.Part("ADXL335", instance="worst", convention="paper"),
                              duration=10, rate=100, seed=1, ideal=True, model="eq3")
    fig, axes = plt.subplots(3, 1, figsize=(9, 9), sharex=True)
    for i, (ax, letter) in enumerate(zip(axes, "xyz")):
        ax.plot(ours.t, ours[:, i] / G0, lw=0.7, label="accelsim, typical ADXL335 (datasheet convention)")
        ax.plot(paper.t, paper[:, i] / G0, lw=0.7, label="the paper's coefficients through eq. (3)")
        ax.axhline(PAPER_REPORTED_G[i], color="k", ls="--", lw=1, label="the paper reports")
        ax.set_ylabel(f"a{letter} (g)")
        ax.grid(alpha=0.3)
    axes[0].set_title("Fig. 4 of the paper: ADXL335 level at Kyiv, 100 Hz")
    axes[0].legend(fontsize=8, loc="center right")
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"{path}: mean of ours (g) {np.round(np.mean(ours, axis=0) / G0, 5)}, "
          f"of the paper's coefficients {np.round(np.mean(paper, axis=0) / G0, 4)}")


def allan_plot(path="allan.png"):
    x = accelsim.simulate(accelsim.Part("ADXL355", instance="seed:7"), duration="1h", seed=2)
    r = accelsim.allan(x, x.rate)
    fig, ax = plt.subplots(figsize=(7, 5))
    for j, name in enumerate(r.columns):
        line, = ax.loglog(r.tau, r.adev[:, j] / G0 * 1e6, "o-", ms=3, label=name)
        ax.fill_between(r.tau, r.ci[:, j, 0] / G0 * 1e6, r.ci[:, j, 1] / G0 * 1e6,
                        color=line.get_color(), alpha=0.2)
        ax.loglog(r.tau, r.fit_adev(r.tau, j) / G0 * 1e6, "--", color=line.get_color(), lw=1)
    white = r.fit[2]["white"]["value"] / G0 * 1e6
    ax.set_title(f"ADXL355 seed:7, 1 h at {x.rate:g} Hz: overlapping ADEV, "
                 f"{r.confidence:.0%} band, fit (z: ν = {white:.1f} µg/√Hz)", fontsize=9)
    ax.set_xlabel("τ (s)")
    ax.set_ylabel("Allan deviation (µg)")
    ax.grid(which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"{path}: {len(r.tau)} τ from {r.tau[0]:g} s to {r.tau[-1]:g} s")


if __name__ == "__main__":
    out = sys.argv[1] if len(sys.argv) > 1 else "."
    fig4(f"{out}/fig4.png")
    allan_plot(f"{out}/allan.png")
