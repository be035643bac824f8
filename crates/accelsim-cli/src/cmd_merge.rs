//! `accelsim merge`: shards of a `montecarlo` or `compare` run (`--shard I/N -o FILE`)
//! put back together — the same members and statistics as the run made in one go.

use std::path::PathBuf;

use accelsim::analysis::montecarlo::Metrics;
use accelsim::analysis::montecarlo_report::{members_table, McStatistics, Ranking};
use accelsim::analysis::shard::{merge, ShardFile, ShardPart};
use anyhow::{anyhow, bail, Result};

/// Merge the shards of a `montecarlo` or `compare` run into the run's report.
///
/// Each shard was written by `accelsim montecarlo … --shard I/N -o shard-I.csv` (or
/// `compare`), anywhere and in any order; merged, the members are those of the run made in
/// one go, bit for bit, and so are the statistics (`montecarlo`: the text or `--json`, and
/// `-o` the members CSV; `compare`: the ranking in `--format`). Shards of different runs
/// (another seed, part, duration, scenario…), a shard given twice and a missing shard are
/// refused, naming the files.
#[derive(clap::Args)]
pub struct Args {
    /// The shard files (all N of one run, any order), e.g. shard-*.csv.
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    /// `montecarlo` shards: CSV of every member's metrics, as `montecarlo -o` writes it.
    #[arg(short, long, allow_hyphen_values = true)]
    output: Option<PathBuf>,
    /// `montecarlo` shards: the statistics as JSON (the library's `McStatistics`).
    #[arg(long)]
    json: bool,
    /// `compare` shards: table, markdown, csv or json (the library's `Ranking`).
    #[arg(long, default_value = "table", value_parser = ["table", "markdown", "csv", "json"])]
    format: String,
}

pub fn run(a: Args) -> Result<()> {
    // [outputs] Every output checked (and against the inputs) before any work.
    let mut plan = crate::outputs::Plan::new();
    for s in &a.shards {
        plan.input("SHARD", s);
    }
    if let Some(p) = &a.output {
        plan.output("-o", p, &["csv"])?;
    }
    let mut shards = Vec::new();
    let mut names = Vec::new();
    for path in &a.shards {
        let name = path.display().to_string();
        let text = accelsim::files::read_to_string_capped(path, accelsim::files::SHARD_LIMIT)
            .map_err(|e| anyhow!("cannot read shard file {name}: {e}"))?;
        shards.push(ShardFile::parse(&text, &name)?);
        names.push(name);
    }
    let whole = merge(&shards, &names)?;
    let mut outs = crate::outputs::Outputs::new();
    let out = if whole.command == "montecarlo" {
        if a.format != "table" {
            bail!("--format is for compare shards; these are montecarlo shards (use --json)");
        }
        let part = &whole.parts[0];
        if let Some(path) = &a.output {
            outs.put(
                path,
                members_table(&part.members).to_csv().as_bytes(),
                format!("wrote {} rows to {}", part.members.len(), path.display()),
            )?;
        }
        let stats = statistics(&whole, part);
        if a.json {
            serde_json::to_string_pretty(&stats)? + "\n"
        } else {
            stats.to_text()
        }
    } else {
        if a.output.is_some() || a.json {
            bail!(
                "-o and --json are for montecarlo shards; these are compare shards (use --format)"
            );
        }
        render_ranking(&ranking(&whole), &a.format)?
    };
    out!("{out}");
    crate::outputs::stdout_flush();
    outs.commit()
}

/// The statistics of a `montecarlo` run's members (elapsed: the shards' sum).
pub(crate) fn statistics(s: &ShardFile, part: &ShardPart) -> McStatistics {
    let mut cfg = s.cfg;
    cfg.rate_hz = part.rate_hz;
    let mut stats = McStatistics::new(&part.name, part.axes, &part.members, &cfg, s.elapsed_s);
    stats.missing_note = s.notes.first().cloned();
    stats
}

/// The ranking of a `compare` run's candidates.
pub(crate) fn ranking(s: &ShardFile) -> Ranking {
    let candidates: Vec<(String, f64, Vec<Metrics>)> = s
        .parts
        .iter()
        .map(|p| (p.name.clone(), p.rate_hz, p.members.clone()))
        .collect();
    let drive = if s.drive == "scenario" {
        "scenario"
    } else {
        "still"
    };
    let mut r = Ranking::new(&candidates, &s.requirements, &s.cfg, drive);
    r.notes = s.notes.clone();
    r
}

/// The ranking as `compare --format` prints it (CSV's notes go to stderr).
pub(crate) fn render_ranking(ranking: &Ranking, format: &str) -> Result<String> {
    Ok(match format {
        "json" => serde_json::to_string_pretty(ranking)? + "\n",
        // Parts with figures taken as perfect are marked †: the notes go to stderr for
        // CSV (to keep it CSV), under the table for Markdown.
        "csv" => {
            for n in &ranking.notes {
                eprintln!("† {n}");
            }
            format!("{}\n{}", ranking.heading(), ranking.table().to_csv())
        }
        "markdown" => {
            let mut t = format!("{}\n{}", ranking.heading(), ranking.table().to_markdown());
            for n in &ranking.notes {
                t.push_str(&format!("\n† {n}\n"));
            }
            t
        }
        _ => ranking.to_text(),
    })
}
