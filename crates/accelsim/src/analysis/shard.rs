//! Monte Carlo campaigns split into shards that run anywhere, in any order, and merge
//! into exactly the run they are parts of.
//!
//! Member k of a run is seeded by (seed, k) alone ([`crate::analysis::montecarlo`]), so
//! the members of a run can be computed in any grouping. Shard i of n (1 ≤ i ≤ n) holds the
//! members
//!
//! ```text
//! ⌊N·(i−1)/n⌋ ≤ k < ⌊N·i/n⌋          (N members in all)
//! ```
//!
//! — contiguous index ranges that cover 0 … N−1 once, whatever n. A shard file
//! ([`ShardFile::to_text`]) is CSV: `# key: value` header lines (the run's settings, the
//! shard, its parts and requirements), then one row per member with every metric in SI
//! written exactly (shortest round-trip decimal), so [`merge`] restores the metrics bit for
//! bit and the statistics of the merged members are those of one run. [`merge`] refuses
//! shards of different runs, a shard given twice or missing, and rows outside a shard's
//! range, naming the file, line and field.

use std::fmt::Write as _;
use std::ops::Range;

use crate::analysis::montecarlo::{McConfig, Metrics, Requirement};
use crate::model::part::Tolerance;
use crate::signal::sim::Chain;
use crate::spec::AxisSet;

/// Version of the shard file format (the first line).
pub const FORMAT: &str = "# accelsim shard v1";

/// Shard `index` of `count` (1-based: `1/3`, `2/3`, `3/3`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// Which shard, 1 … count.
    pub index: usize,
    /// How many shards the run is split into, ≥ 1.
    pub count: usize,
}

impl Shard {
    /// The whole run as one shard.
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    /// `i/n` with 1 ≤ i ≤ n.
    pub fn parse(text: &str) -> Result<Shard, String> {
        let bad = || {
            format!(
                "shard `{text}`: write I/N with 1 ≤ I ≤ N, e.g. 2/7 (the second of seven shards)"
            )
        };
        let (i, n) = text.trim().split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        Shard::new(index, count).ok_or_else(bad)
    }

    /// Shard `index` of `count`, `None` unless 1 ≤ index ≤ count.
    pub fn new(index: usize, count: usize) -> Option<Shard> {
        (count >= 1 && (1..=count).contains(&index)).then_some(Shard { index, count })
    }

    /// The member indices of this shard of a run of `members`: ⌊N·(i−1)/n⌋ … ⌊N·i/n⌋
    /// (exclusive), in u128 so no product overflows.
    pub fn members(&self, members: usize) -> Range<usize> {
        let at = |i: usize| ((members as u128 * i as u128) / self.count as u128) as usize;
        at(self.index - 1)..at(self.index)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// One candidate part of a shard: its name as reported (with `†` where figures were taken
/// as perfect), sensed axes, its own sample rate and its members' metrics.
#[derive(Debug, Clone, PartialEq)]
pub struct ShardPart {
    /// Name as reported.
    pub name: String,
    /// Sensed axes.
    pub axes: AxisSet,
    /// Sample rate, Hz (a digital part's ODR).
    pub rate_hz: f64,
    /// The shard's members of this part, in index order.
    pub members: Vec<Metrics>,
}

/// A shard of a `montecarlo` (one part) or `compare` (parts and requirements) run.
#[derive(Debug, Clone, PartialEq)]
pub struct ShardFile {
    /// `montecarlo` or `compare`.
    pub command: String,
    /// This shard.
    pub shard: Shard,
    /// The run's settings (members: all of the run's, not the shard's).
    pub cfg: McConfig,
    /// `still` or `scenario`.
    pub drive: String,
    /// The other settings that change the members (orientation, site, scenario digest,
    /// ODR, filters, missing-figure policy…) as `key=value`, compared by [`merge`].
    pub options: Vec<(String, String)>,
    /// The requirements (`compare`).
    pub requirements: Vec<Requirement>,
    /// Notes the run reports (figures a spec lacks, and what they became).
    pub notes: Vec<String>,
    /// Wall-clock seconds of the shard (not compared).
    pub elapsed_s: f64,
    /// The parts.
    pub parts: Vec<ShardPart>,
}

const COLUMNS: &str = "part,index,bias_x_mps2,bias_y_mps2,bias_z_mps2,scale_x,scale_y,scale_z,mean_x_mps2,mean_y_mps2,mean_z_mps2,tilt_deg,velocity_drift_mps,position_drift_m,noise_mps2,saturation_margin";

fn requirement_text(r: &Requirement) -> String {
    match *r {
        Requirement::TiltDeg(x) => format!("tilt_deg={x}"),
        Requirement::VelocityMps(x) => format!("velocity_mps={x}"),
        Requirement::PositionM(x) => format!("position_m={x}"),
        Requirement::NoiseMps2(x) => format!("noise_mps2={x}"),
        Requirement::SaturationMargin(x) => format!("saturation_margin={x}"),
    }
}

fn parse_requirement(text: &str) -> Result<Requirement, String> {
    let (k, v) = text.split_once('=').ok_or("write KIND=LIMIT")?;
    let x: f64 = v
        .parse()
        .map_err(|_| format!("limit `{v}` is not a number"))?;
    Ok(match k {
        "tilt_deg" => Requirement::TiltDeg(x),
        "velocity_mps" => Requirement::VelocityMps(x),
        "position_m" => Requirement::PositionM(x),
        "noise_mps2" => Requirement::NoiseMps2(x),
        "saturation_margin" => Requirement::SaturationMargin(x),
        _ => {
            return Err(format!(
            "`{k}`: valid are tilt_deg, velocity_mps, position_m, noise_mps2, saturation_margin"
        ))
        }
    })
}

fn chain_text(c: &Chain) -> String {
    let on = |b: bool| if b { "1" } else { "0" };
    format!(
        "slow_noise={},turn_on_bias={},filter={},temperature={},saturation={}",
        on(c.slow_noise),
        on(c.turn_on_bias),
        on(c.filter),
        on(c.temperature),
        on(c.saturation)
    )
}

fn parse_chain(text: &str) -> Result<Chain, String> {
    let mut c = Chain::default();
    for item in text.split(',') {
        let (k, v) = item.split_once('=').ok_or("write NAME=0|1,…")?;
        let b = match v {
            "0" => false,
            "1" => true,
            _ => return Err(format!("{k}: `{v}` is not 0 or 1")),
        };
        match k {
            "slow_noise" => c.slow_noise = b,
            "turn_on_bias" => c.turn_on_bias = b,
            "filter" => c.filter = b,
            "temperature" => c.temperature = b,
            "saturation" => c.saturation = b,
            _ => return Err(format!("unknown term `{k}`")),
        }
    }
    Ok(c)
}

/// An optional value as a cell (empty: none).
fn opt(x: Option<f64>) -> String {
    x.map_or(String::new(), |v| v.to_string())
}

impl ShardFile {
    /// The shard as text: the header, then the member rows (f64 in shortest round-trip
    /// decimal, so reading gives back the same bits).
    pub fn to_text(&self) -> String {
        let c = &self.cfg;
        let mut out = format!("{FORMAT}\n");
        let mut kv = |k: &str, v: &str| {
            let _ = writeln!(out, "# {k}: {v}");
        };
        kv("command", &self.command);
        kv("shard", &self.shard.to_string());
        kv("members", &c.members.to_string());
        kv("seed", &c.seed.to_string());
        kv("tolerance", tolerance_name(c.tolerance));
        kv("duration_s", &c.duration_s.to_string());
        kv("rate_hz", &c.rate_hz.to_string());
        kv("white_noise", if c.white_noise { "1" } else { "0" });
        kv("chain", &chain_text(&c.chain));
        kv("drive", &self.drive);
        for (k, v) in &self.options {
            kv("option", &format!("{k}={v}"));
        }
        for r in &self.requirements {
            kv("requirement", &requirement_text(r));
        }
        for n in &self.notes {
            kv("note", &n.replace('\n', " "));
        }
        for p in &self.parts {
            kv(
                "part",
                &format!("{},{},{}", p.axes.letters(), p.rate_hz, p.name),
            );
        }
        kv("elapsed_s", &self.elapsed_s.to_string());
        out.push_str(COLUMNS);
        out.push('\n');
        for p in &self.parts {
            for m in &p.members {
                let _ = writeln!(
                    out,
                    "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                    csv_cell(&p.name),
                    m.index,
                    m.bias_mps2[0],
                    m.bias_mps2[1],
                    m.bias_mps2[2],
                    m.scale_error[0],
                    m.scale_error[1],
                    m.scale_error[2],
                    m.mean_mps2[0],
                    m.mean_mps2[1],
                    m.mean_mps2[2],
                    opt(m.tilt_error_deg),
                    m.velocity_drift_mps,
                    m.position_drift_m,
                    m.noise_mps2,
                    m.saturation_margin
                );
            }
        }
        out
    }
}

fn tolerance_name(t: Tolerance) -> &'static str {
    match t {
        Tolerance::Normal3Sigma => "normal",
        Tolerance::Uniform => "uniform",
    }
}

/// A part name as a CSV cell (quoted when it holds a comma or quote).
fn csv_cell(s: &str) -> String {
    if s.contains([',', '"']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A bad shard file, or shards that are not of one run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ShardError {
    /// A line of a file is malformed.
    #[error("{file}:{line}: {field}: {message}")]
    Line {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// The header key or column.
        field: String,
        /// What is wrong and what is valid.
        message: String,
    },
    /// The shards do not fit together.
    #[error("{0}")]
    Mismatch(String),
}

fn line_err(file: &str, line: usize, field: &str, message: impl Into<String>) -> ShardError {
    ShardError::Line {
        file: file.into(),
        line,
        field: field.into(),
        message: message.into(),
    }
}

/// The header while it is read: each key's value and line.
#[derive(Default)]
struct Header {
    single: Vec<(String, String, usize)>,
    options: Vec<(String, String)>,
    requirements: Vec<Requirement>,
    notes: Vec<String>,
    parts: Vec<ShardPart>,
}

impl Header {
    fn get(&self, file: &str, key: &str) -> Result<(&str, usize), ShardError> {
        self.single
            .iter()
            .find(|(k, _, _)| k == key)
            .map(|(_, v, l)| (v.as_str(), *l))
            .ok_or_else(|| {
                line_err(
                    file,
                    1,
                    key,
                    format!("the header has no `# {key}:` line: not a complete shard file"),
                )
            })
    }

    fn number<T: std::str::FromStr>(
        &self,
        file: &str,
        key: &str,
        what: &str,
    ) -> Result<T, ShardError> {
        let (v, l) = self.get(file, key)?;
        v.parse()
            .map_err(|_| line_err(file, l, key, format!("`{v}` is not {what}")))
    }
}

/// Reads one header line `# key: value` into `h`.
fn header_line(h: &mut Header, file: &str, no: usize, line: &str) -> Result<(), ShardError> {
    let body = line.trim_start_matches('#').trim_start();
    let (key, value) = body
        .split_once(": ")
        .ok_or_else(|| line_err(file, no, "header", "write `# key: value`"))?;
    let bad = |m: String| line_err(file, no, key, m);
    match key {
        "option" => {
            let (k, v) = value
                .split_once('=')
                .ok_or_else(|| bad("write NAME=VALUE".into()))?;
            h.options.push((k.into(), v.into()));
        }
        "requirement" => h.requirements.push(parse_requirement(value).map_err(bad)?),
        "note" => h.notes.push(value.into()),
        "part" => {
            let mut it = value.splitn(3, ',');
            let (axes, rate, name) = match (it.next(), it.next(), it.next()) {
                (Some(a), Some(r), Some(n)) if !n.is_empty() => (a, r, n),
                _ => return Err(bad("write AXES,RATE_HZ,NAME (e.g. xyz,100,ADXL335)".into())),
            };
            let mut set = [false; 3];
            for ch in axes.chars() {
                match ch {
                    'x' => set[0] = true,
                    'y' => set[1] = true,
                    'z' => set[2] = true,
                    _ => return Err(bad(format!("axes `{axes}`: letters x, y, z"))),
                }
            }
            let rate_hz: f64 = rate
                .parse()
                .ok()
                .filter(|r: &f64| r.is_finite() && *r > 0.0)
                .ok_or_else(|| bad(format!("rate `{rate}` is not a positive number of Hz")))?;
            h.parts.push(ShardPart {
                name: name.into(),
                axes: AxisSet(set),
                rate_hz,
                members: Vec::new(),
            });
        }
        "command" | "shard" | "members" | "seed" | "tolerance" | "duration_s" | "rate_hz"
        | "white_noise" | "chain" | "drive" | "elapsed_s" => {
            if h.single.iter().any(|(k, _, _)| k == key) {
                return Err(bad("given twice".into()));
            }
            h.single.push((key.into(), value.into(), no));
        }
        _ => return Err(bad("unknown header key".into())),
    }
    Ok(())
}

impl ShardFile {
    /// Parses a shard file's text; `file` names it in errors (`file:line: field: …`).
    pub fn parse(text: &str, file: &str) -> Result<ShardFile, ShardError> {
        let mut lines = text.lines().enumerate().map(|(k, l)| (k + 1, l));
        match lines.next() {
            Some((_, l)) if l.trim_end() == FORMAT => {}
            _ => return Err(line_err(file, 1, "format", format!("not an accelsim shard file: the first line must be `{FORMAT}` (write shards with --shard I/N -o FILE)"))),
        }
        let mut h = Header::default();
        let mut columns_line = None;
        for (no, line) in lines.by_ref() {
            if line.starts_with('#') {
                header_line(&mut h, file, no, line)?;
            } else {
                if line.trim_end() != COLUMNS {
                    return Err(line_err(
                        file,
                        no,
                        "columns",
                        format!("expected the column line `{COLUMNS}`"),
                    ));
                }
                columns_line = Some(no);
                break;
            }
        }
        if columns_line.is_none() {
            return Err(line_err(
                file,
                text.lines().count(),
                "columns",
                "the file ends before the column line",
            ));
        }
        let mut s = ShardFile::from_header(&h, file)?;
        s.parts = h.parts;
        for (no, line) in lines {
            if line.is_empty() {
                continue;
            }
            let (part, m) = member_row(line, file, no)?;
            let p = s.parts.iter_mut().find(|p| p.name == part).ok_or_else(|| {
                line_err(
                    file,
                    no,
                    "part",
                    format!("`{part}` is not one of the header's `# part:` lines"),
                )
            })?;
            p.members.push(m);
        }
        s.check_ranges(file)?;
        Ok(s)
    }

    fn from_header(h: &Header, file: &str) -> Result<ShardFile, ShardError> {
        let (command, l) = h.get(file, "command")?;
        if command != "montecarlo" && command != "compare" {
            return Err(line_err(
                file,
                l,
                "command",
                format!("`{command}`: valid are montecarlo, compare"),
            ));
        }
        let (shard, l) = h.get(file, "shard")?;
        let shard = Shard::parse(shard).map_err(|m| line_err(file, l, "shard", m))?;
        let (tol, l) = h.get(file, "tolerance")?;
        let tolerance = match tol {
            "normal" => Tolerance::Normal3Sigma,
            "uniform" => Tolerance::Uniform,
            _ => {
                return Err(line_err(
                    file,
                    l,
                    "tolerance",
                    format!("`{tol}`: valid are normal, uniform"),
                ))
            }
        };
        let (chain, l) = h.get(file, "chain")?;
        let chain = parse_chain(chain).map_err(|m| line_err(file, l, "chain", m))?;
        let (wn, l) = h.get(file, "white_noise")?;
        let white_noise = match wn {
            "1" => true,
            "0" => false,
            _ => {
                return Err(line_err(
                    file,
                    l,
                    "white_noise",
                    format!("`{wn}` is not 0 or 1"),
                ))
            }
        };
        let (drive, l) = h.get(file, "drive")?;
        if drive != "still" && drive != "scenario" {
            return Err(line_err(
                file,
                l,
                "drive",
                format!("`{drive}`: valid are still, scenario"),
            ));
        }
        if h.parts.is_empty() {
            return Err(line_err(
                file,
                1,
                "part",
                "the header names no part (`# part: AXES,RATE_HZ,NAME`)",
            ));
        }
        let cfg = McConfig {
            members: h.number(file, "members", "a whole number")?,
            seed: h.number(file, "seed", "a whole number")?,
            tolerance,
            rate_hz: h.number(file, "rate_hz", "a number of Hz")?,
            duration_s: h.number(file, "duration_s", "a number of seconds")?,
            white_noise,
            chain,
        };
        Ok(ShardFile {
            command: command.into(),
            shard,
            cfg,
            drive: drive.into(),
            options: h.options.clone(),
            requirements: h.requirements.clone(),
            notes: h.notes.clone(),
            elapsed_s: h.number(file, "elapsed_s", "a number of seconds")?,
            parts: Vec::new(),
        })
    }

    /// Every part has exactly the shard's members, in index order.
    fn check_ranges(&self, file: &str) -> Result<(), ShardError> {
        let want = self.shard.members(self.cfg.members);
        for p in &self.parts {
            let got: Vec<usize> = p.members.iter().map(|m| m.index).collect();
            if !got.iter().copied().eq(want.clone()) {
                return Err(ShardError::Mismatch(format!(
                    "{file}: part {}: shard {} of a run of {} members must hold members {}…{} in order, it holds {} rows{}",
                    p.name,
                    self.shard,
                    self.cfg.members,
                    want.start,
                    want.end.saturating_sub(1),
                    got.len(),
                    got.first().map_or(String::new(), |f| format!(" from member {f}"))
                )));
            }
        }
        Ok(())
    }
}

/// A row's first cell (a part name, CSV-quoted where it holds a comma or quote) and the rest.
fn split_name(line: &str) -> Option<(String, &str)> {
    let Some(q) = line.strip_prefix('"') else {
        let (n, r) = line.split_once(',').unwrap_or((line, ""));
        return Some((n.to_string(), r));
    };
    let mut name = String::new();
    let mut chars = q.char_indices();
    while let Some((i, c)) = chars.next() {
        if c != '"' {
            name.push(c);
        } else if q[i + 1..].starts_with('"') {
            name.push('"');
            chars.next();
        } else {
            return Some((name, q[i + 1..].strip_prefix(',').unwrap_or("")));
        }
    }
    None
}

/// One member row: the part's name and the metrics.
fn member_row(line: &str, file: &str, no: usize) -> Result<(String, Metrics), ShardError> {
    let (name, rest) =
        split_name(line).ok_or_else(|| line_err(file, no, "part", "unclosed quote"))?;
    let cells: Vec<&str> = rest.split(',').collect();
    let names: Vec<&str> = COLUMNS.split(',').skip(1).collect();
    if cells.len() != names.len() {
        return Err(line_err(
            file,
            no,
            "row",
            format!(
                "{} cells after the part, expected {} ({})",
                cells.len(),
                names.len(),
                names.join(",")
            ),
        ));
    }
    let f = |k: usize| -> Result<f64, ShardError> {
        cells[k].parse::<f64>().map_err(|_| {
            line_err(
                file,
                no,
                names[k],
                format!("`{}` is not a number", cells[k]),
            )
        })
    };
    let index = cells[0].parse::<usize>().map_err(|_| {
        line_err(
            file,
            no,
            "index",
            format!("`{}` is not a member index", cells[0]),
        )
    })?;
    let tilt = if cells[10].is_empty() {
        None
    } else {
        Some(f(10)?)
    };
    Ok((
        name,
        Metrics {
            index,
            bias_mps2: [f(1)?, f(2)?, f(3)?],
            scale_error: [f(4)?, f(5)?, f(6)?],
            mean_mps2: [f(7)?, f(8)?, f(9)?],
            tilt_error_deg: tilt,
            velocity_drift_mps: f(11)?,
            position_drift_m: f(12)?,
            noise_mps2: f(13)?,
            saturation_margin: f(14)?,
        },
    ))
}

/// Shards of one run, merged: the run's settings (the first shard's, shard 1/1), every
/// part's members in index order, and the sum of the shards' wall-clock seconds.
///
/// Refused: shards whose settings differ (command, members, seed, tolerance, duration,
/// rate, chain, drive, options, requirements, parts, notes), a different shard count, a
/// shard given twice or missing. `files` names each shard in the messages.
pub fn merge(shards: &[ShardFile], files: &[String]) -> Result<ShardFile, ShardError> {
    let first = shards
        .first()
        .ok_or_else(|| ShardError::Mismatch("no shard files given".into()))?;
    let n = first.shard.count;
    let name = |k: usize| {
        files
            .get(k)
            .cloned()
            .unwrap_or_else(|| format!("shard #{}", k + 1))
    };
    let mut seen: Vec<Option<usize>> = vec![None; n];
    for (k, s) in shards.iter().enumerate() {
        if let Some(what) = differs(first, s) {
            return Err(ShardError::Mismatch(format!(
                "{} and {} are not shards of one run: {what} differs",
                name(0),
                name(k)
            )));
        }
        if s.shard.count != n {
            return Err(ShardError::Mismatch(format!(
                "{} is shard {}, {} shard {}: all must be of one split (I/{n})",
                name(k),
                s.shard,
                name(0),
                first.shard
            )));
        }
        let slot = &mut seen[s.shard.index - 1];
        if let Some(j) = *slot {
            return Err(ShardError::Mismatch(format!(
                "shard {} given twice: {} and {}",
                s.shard,
                name(j),
                name(k)
            )));
        }
        *slot = Some(k);
    }
    let missing: Vec<String> = (0..n)
        .filter(|i| seen[*i].is_none())
        .map(|i| format!("{}/{n}", i + 1))
        .collect();
    if !missing.is_empty() {
        return Err(ShardError::Mismatch(format!(
            "shards missing: {} (give all {n} shards of the run)",
            missing.join(", ")
        )));
    }
    let mut out = first.clone();
    out.shard = Shard::WHOLE;
    out.elapsed_s = shards.iter().map(|s| s.elapsed_s).sum();
    for (j, part) in out.parts.iter_mut().enumerate() {
        part.members = seen
            .iter()
            .flat_map(|k| {
                shards[k.expect("all present")].parts[j]
                    .members
                    .iter()
                    .copied()
            })
            .collect();
    }
    Ok(out)
}

/// The first setting in which two shards differ (their parts compared by name, axes and
/// rate), or `None`.
fn differs(a: &ShardFile, b: &ShardFile) -> Option<&'static str> {
    let same_parts = a.parts.len() == b.parts.len()
        && a.parts
            .iter()
            .zip(&b.parts)
            .all(|(x, y)| x.name == y.name && x.axes == y.axes && x.rate_hz == y.rate_hz);
    [
        (a.command == b.command, "the command"),
        (a.cfg.members == b.cfg.members, "the number of members"),
        (a.cfg.seed == b.cfg.seed, "the seed"),
        (a.cfg.tolerance == b.cfg.tolerance, "the tolerance"),
        (a.cfg.duration_s == b.cfg.duration_s, "the duration"),
        (a.cfg.rate_hz == b.cfg.rate_hz, "the rate"),
        (
            a.cfg.white_noise == b.cfg.white_noise && a.cfg.chain == b.cfg.chain,
            "the signal chain",
        ),
        (a.drive == b.drive, "the drive (still or scenario)"),
        (
            a.options == b.options,
            "an option (orientation, site, scenario, ODR, filter or missing-figure policy)",
        ),
        (a.requirements == b.requirements, "the requirements"),
        (same_parts, "the parts"),
        (a.notes == b.notes, "the notes"),
    ]
    .into_iter()
    .find(|(same, _)| !same)
    .map(|(_, what)| what)
}

/// A 64-bit FNV-1a digest of `bytes` as 16 hex digits: how a shard names the inputs it
/// was computed from (a scenario file, a part's derived parameters) without carrying them,
/// so shards of different inputs are refused by [`merge`]. Not cryptographic.
pub fn digest(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The options of a run that change its members and that [`ShardFile`]'s own fields do
/// not hold, as `key=value` pairs, the same whoever builds them (the CLI, the Python
/// package): `orientation` (roll,pitch,yaw degrees; still runs), `site`
/// (lat,lon,height), `scenario` (digest of the scenario file's text), `missing` (the
/// policy's name) and, per part, `params.NAME` (digest of its derived parameters at its
/// rate, [`crate::model::params::Params`]'s debug form, so an edited spec file or another
/// ODR or filter is told apart).
pub fn run_options(
    orientation: Option<[f64; 3]>,
    site: [f64; 3],
    scenario_text: Option<&str>,
    missing: &str,
    parts: &[(&str, &crate::model::params::Params)],
) -> Vec<(String, String)> {
    let three = |v: [f64; 3]| format!("{},{},{}", v[0], v[1], v[2]);
    let mut out = Vec::new();
    if let Some(o) = orientation {
        out.push(("orientation".to_string(), three(o)));
    }
    out.push(("site".to_string(), three(site)));
    if let Some(t) = scenario_text {
        out.push(("scenario".to_string(), digest(t.as_bytes())));
    }
    out.push(("missing".to_string(), missing.to_string()));
    for (name, p) in parts {
        out.push((
            format!("params.{name}"),
            digest(format!("{p:?}").as_bytes()),
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_cover_every_member_once() {
        for members in [0usize, 1, 5, 20, 1001] {
            for n in 1..=9 {
                let mut next = 0;
                for i in 1..=n {
                    let r = Shard::new(i, n).unwrap().members(members);
                    assert_eq!(r.start, next);
                    next = r.end;
                }
                assert_eq!(next, members);
            }
        }
    }

    #[test]
    fn parse_refuses_out_of_range() {
        assert_eq!(Shard::parse("2/3"), Ok(Shard { index: 2, count: 3 }));
        for bad in ["0/3", "4/3", "1/0", "x/2", "3", ""] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    fn sample(shard: Shard, members: usize) -> ShardFile {
        let m = |k: usize| Metrics {
            index: k,
            bias_mps2: [0.1 + k as f64 / 3.0, -1e-300, 5e-324],
            scale_error: [1.0 / 7.0, 0.0, -0.0],
            mean_mps2: [0.0, 0.0, 9.81],
            tilt_error_deg: k.is_multiple_of(2).then_some(0.3),
            velocity_drift_mps: f64::INFINITY,
            position_drift_m: 1e300,
            noise_mps2: 0.1 + 0.2,
            saturation_margin: -0.5,
        };
        ShardFile {
            command: "compare".into(),
            shard,
            cfg: McConfig {
                members,
                seed: 9,
                tolerance: Tolerance::Uniform,
                rate_hz: 100.0,
                duration_s: 2.5,
                white_noise: true,
                chain: Chain::full(),
            },
            drive: "still".into(),
            options: vec![("site".into(), "kyiv".into())],
            requirements: vec![
                Requirement::TiltDeg(0.1),
                Requirement::SaturationMargin(0.2),
            ],
            notes: vec!["X: not in the spec".into()],
            elapsed_s: 0.5,
            parts: vec![ShardPart {
                name: "A, \"quoted\" †".into(),
                axes: AxisSet([true, false, true]),
                rate_hz: 125.0,
                members: shard.members(members).map(m).collect(),
            }],
        }
    }

    #[test]
    fn text_round_trips_bit_for_bit() {
        let s = sample(Shard { index: 2, count: 3 }, 10);
        let back = ShardFile::parse(&s.to_text(), "s.csv").unwrap();
        assert_eq!(back.to_text(), s.to_text());
        let bits = |f: &ShardFile| {
            f.parts[0]
                .members
                .iter()
                .map(|m| m.scale_error[2].to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&back), bits(&s));
        assert_eq!(back, s);
    }

    #[test]
    fn merge_restores_the_whole_and_refuses_mismatches() {
        let whole = sample(Shard::WHOLE, 10);
        let parts: Vec<ShardFile> = [3, 1, 2]
            .iter()
            .map(|&i| sample(Shard { index: i, count: 3 }, 10))
            .collect();
        let files = vec!["c".to_string(), "a".into(), "b".into()];
        let merged = merge(&parts, &files).unwrap();
        assert_eq!(merged.parts, whole.parts);
        let err = merge(&parts[..2], &files).unwrap_err().to_string();
        assert!(err.contains("shards missing: 2/3"), "{err}");
        let twice = vec![parts[0].clone(), parts[0].clone(), parts[1].clone()];
        assert!(merge(&twice, &files)
            .unwrap_err()
            .to_string()
            .contains("given twice"));
        let mut other = parts.clone();
        other[1].cfg.seed = 10;
        let err = merge(&other, &files).unwrap_err().to_string();
        assert!(
            err.contains("c and a are not shards of one run: the seed differs"),
            "{err}"
        );
    }

    #[test]
    fn bad_lines_name_file_line_and_field() {
        let text = sample(Shard { index: 1, count: 2 }, 4).to_text();
        let bad = text.replace("# seed: 9", "# seed: nine");
        let err = ShardFile::parse(&bad, "s.csv").unwrap_err().to_string();
        assert!(
            err.starts_with("s.csv:5: seed: `nine` is not a whole number"),
            "{err}"
        );
        let rows = text.lines().count();
        let bad = text.replacen(",0.30000000000000004,", ",x,", 1);
        let err = ShardFile::parse(&bad, "s.csv").unwrap_err().to_string();
        assert!(err.contains("noise_mps2: `x` is not a number"), "{err}");
        assert!(err.starts_with(&format!("s.csv:{}:", rows - 1)), "{err}");
        let err = ShardFile::parse("index,x\n", "m.csv")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("m.csv:1: format: not an accelsim shard file"),
            "{err}"
        );
    }
}
