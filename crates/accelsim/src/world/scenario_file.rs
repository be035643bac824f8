//! Scenario files (TOML) and trajectory CSVs: reading motion descriptions with errors that
//! name the file, line, column and field.
//!
//! ```text
//! gravity = "9.8106 m/s^2"        # optional; otherwise the caller's site gravity
//! seed = 1                        # random vibration phases, tumble yaws
//!
//! [[segment]]
//! kind = "still"                  # still | rotate | sine | random | six_position | tumble | trajectory
//! orientation = [0, 0, 0]         # roll, pitch, yaw in degrees (omit: keep the last attitude)
//! duration = "10 s"
//!
//! [[segment]]
//! kind = "rotate"
//! axis = [0, 1, 0]                # sensor frame
//! rate = "90 deg/s"
//! duration = "1 s"
//! lever_arm = [0.1, 0, 0]         # m, sensor frame, from the rotation centre (optional)
//!
//! [[segment]]
//! kind = "sine"   axis = [0, 0, 1]   amplitude = "0.5 g"   frequency = "50 Hz"   duration = "5 s"
//!
//! [[segment]]
//! kind = "random" axis = [0, 0, 1]   psd = [["20 Hz", "0.01 g^2/Hz"], ["2000 Hz", "0.01 g^2/Hz"]]
//! duration = "10 s"               tones = 256 (optional)
//!
//! [[segment]]
//! kind = "six_position"  hold = "10 s"  move = "2 s"
//! [[segment]]
//! kind = "tumble"  poses = 12  hold = "3 s"  move = "2 s"
//! [[segment]]
//! kind = "trajectory"  file = "traj.csv"      # relative to the scenario file
//! ```
//!
//! A trajectory CSV has a header and one row per time, strictly increasing from 0, with
//! either the specific force in the sensor frame (`t_s,fx_g,fy_g,fz_g` or `_mps2`), or the
//! acceleration in the local east-north-up frame (`ax_mps2,ay_mps2,az_mps2` or `_g`) plus
//! the attitude as a unit quaternion (`qw,qx,qy,qz`, sensor → local) or Euler angles
//! (`roll_deg,pitch_deg,yaw_deg`); then f_b = Rᵀ·(a_n + (0, 0, g)).

use std::path::Path;

use nalgebra::{Quaternion, Rotation3, Unit, UnitQuaternion, Vector3};
use serde::Deserialize;
use toml::Spanned;

use crate::spec::line_col;
use crate::spec::units::{parse_quantity, Dimension, MAX_ABS_ACCEL_MPS2, STANDARD_GRAVITY_MPS2};
use crate::world::motion::{
    attitude_after, move_between, pose_sequence, random_tones, Motion, MotionError, Segment,
    Trajectory,
};
use crate::world::scenario::Orientation;

/// Largest rotation rate a scenario accepts, rad/s (10⁶ rad/s, about 1.6·10⁵ rev/s).
///
/// A bound on input sanity, far beyond any rotation a sensor is mounted on, so that angles
/// ω·t and centripetal terms ω²·r stay finite; not a property of a part.
pub const MAX_RATE_RAD_S: f64 = 1e6;

/// Highest motion frequency a scenario accepts (sine, random PSD breakpoints), Hz (10⁹ Hz):
/// a bound on input sanity that keeps phases 2π·f·t finite.
pub const MAX_FREQUENCY_HZ: f64 = 1e9;

/// A bad scenario or trajectory file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}:{line}:{column}: {field}: {message}")]
pub struct ScenarioError {
    /// File.
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// Field (e.g. `segment[2].rate`, or a CSV column).
    pub field: String,
    /// What is wrong and what is valid.
    pub message: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    gravity: Option<Spanned<String>>,
    seed: Option<u64>,
    segment: Vec<Spanned<RawSegment>>,
}

/// A PSD breakpoint as written: (frequency, level).
type PsdPoint = (Spanned<String>, Spanned<String>);

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSegment {
    kind: Spanned<String>,
    orientation: Option<Spanned<Vec<f64>>>,
    duration: Option<Spanned<String>>,
    axis: Option<Spanned<Vec<f64>>>,
    rate: Option<Spanned<String>>,
    lever_arm: Option<Spanned<Vec<f64>>>,
    amplitude: Option<Spanned<String>>,
    frequency: Option<Spanned<String>>,
    phase: Option<Spanned<String>>,
    psd: Option<Spanned<Vec<PsdPoint>>>,
    tones: Option<Spanned<i64>>,
    hold: Option<Spanned<String>>,
    #[serde(rename = "move")]
    move_: Option<Spanned<String>>,
    poses: Option<Spanned<i64>>,
    file: Option<Spanned<String>>,
}

struct Ctx<'a> {
    file: &'a str,
    text: &'a str,
}

impl Ctx<'_> {
    fn err(
        &self,
        span: std::ops::Range<usize>,
        field: &str,
        message: impl Into<String>,
    ) -> ScenarioError {
        let (line, column) = line_col(self.text, span.start);
        ScenarioError {
            file: self.file.into(),
            line,
            column,
            field: field.into(),
            message: message.into(),
        }
    }
    fn qty(&self, s: &Spanned<String>, field: &str, dim: Dimension) -> Result<f64, ScenarioError> {
        let q = parse_quantity(s.get_ref()).map_err(|e| {
            self.err(
                s.span(),
                field,
                format!("{e}; valid units: {}", dim.units().join(", ")),
            )
        })?;
        if q.dimension != dim {
            return Err(self.err(
                s.span(),
                field,
                format!(
                    "`{}` is {}, but {field} is {}; valid units: {}",
                    s.get_ref(),
                    q.dimension.describe(),
                    dim.describe(),
                    dim.units().join(", ")
                ),
            ));
        }
        Ok(q.value)
    }
    fn need<'b, T>(
        &self,
        v: &'b Option<Spanned<T>>,
        seg: &Spanned<RawSegment>,
        field: &str,
        kind: &str,
    ) -> Result<&'b Spanned<T>, ScenarioError> {
        v.as_ref().ok_or_else(|| {
            self.err(
                seg.span(),
                field,
                format!(
                    "a `{kind}` segment needs `{}`",
                    field.rsplit('.').next().unwrap_or(field)
                ),
            )
        })
    }
    fn positive(
        &self,
        s: &Spanned<String>,
        field: &str,
        dim: Dimension,
    ) -> Result<f64, ScenarioError> {
        let x = self.qty(s, field, dim)?;
        if x.is_nan() || x <= 0.0 {
            return Err(self.err(
                s.span(),
                field,
                format!("must be positive (got `{}`)", s.get_ref()),
            ));
        }
        Ok(x)
    }
    /// A quantity whose magnitude is at most `max` (in SI units, `unit` names them).
    fn bounded(
        &self,
        s: &Spanned<String>,
        field: &str,
        dim: Dimension,
        max: f64,
        unit: &str,
    ) -> Result<f64, ScenarioError> {
        let x = self.qty(s, field, dim)?;
        if x.is_nan() || x.abs() > max {
            return Err(self.err(
                s.span(),
                field,
                format!(
                    "`{}` is beyond the valid range ±{max:e} {unit} (a unit mistake?)",
                    s.get_ref()
                ),
            ));
        }
        Ok(x)
    }
    fn vec3(&self, v: &Spanned<Vec<f64>>, field: &str) -> Result<Vector3<f64>, ScenarioError> {
        match v.get_ref().as_slice() {
            [x, y, z] if x.is_finite() && y.is_finite() && z.is_finite() => {
                Ok(Vector3::new(*x, *y, *z))
            }
            _ => Err(self.err(v.span(), field, "give three finite numbers, e.g. [0, 0, 1]")),
        }
    }
    fn axis(
        &self,
        v: &Spanned<Vec<f64>>,
        field: &str,
    ) -> Result<Unit<Vector3<f64>>, ScenarioError> {
        let a = self.vec3(v, field)?;
        Unit::try_new(a, 1e-12)
            .ok_or_else(|| self.err(v.span(), field, "the axis must not be zero"))
    }
}

/// Reads a scenario file's text; `file` names it in errors and locates trajectory files.
/// `site_gravity_mps2` is used unless the file sets `gravity`.
pub fn parse_scenario(
    text: &str,
    file: &str,
    site_gravity_mps2: f64,
) -> Result<Motion, ScenarioError> {
    let cx = Ctx { file, text };
    let raw: RawScenario = toml::from_str(text).map_err(|e| {
        let span = e.span().unwrap_or(0..0);
        cx.err(span, "(toml)", e.message().trim().to_string())
    })?;
    let g = match &raw.gravity {
        Some(s) => {
            let g = cx.positive(s, "gravity", Dimension::Acceleration)?;
            if !(9.7..=9.9).contains(&g) {
                return Err(cx.err(
                    s.span(),
                    "gravity",
                    format!("{g} m/s² is not a gravity on Earth's surface (9.7 … 9.9 m/s²)"),
                ));
            }
            g
        }
        None => site_gravity_mps2,
    };
    let seed = raw.seed.unwrap_or(0);
    let mut segments = Vec::new();
    if raw.segment.is_empty() {
        return Err(cx.err(
            0..0,
            "segment",
            "no [[segment]] tables: a scenario needs at least one",
        ));
    }
    for (k, seg) in raw.segment.iter().enumerate() {
        let parsed = parse_segment(&cx, seg, k, seed, file, g, &segments)?;
        segments.extend(parsed);
    }
    Motion::new(segments, g).map_err(|e| match e {
        MotionError::Duration { index, .. } => cx.err(
            raw.segment[index - 1].span(),
            &format!("segment[{index}]"),
            e.to_string(),
        ),
        other => cx.err(0..0, "segment", other.to_string()),
    })
}

/// One `[[segment]]` table being read: the context for its fields' errors.
struct SegCx<'a> {
    cx: &'a Ctx<'a>,
    seg: &'a Spanned<RawSegment>,
    /// 0-based index of the table.
    k: usize,
    kind: &'a str,
}

impl SegCx<'_> {
    fn raw(&self) -> &RawSegment {
        self.seg.get_ref()
    }
    /// `segment[k+1].name`.
    fn f(&self, name: &str) -> String {
        format!("segment[{}].{name}", self.k + 1)
    }
    /// A field this kind requires.
    fn need<'b, T>(
        &self,
        v: &'b Option<Spanned<T>>,
        name: &str,
    ) -> Result<&'b Spanned<T>, ScenarioError> {
        self.cx.need(v, self.seg, &self.f(name), self.kind)
    }
    /// `duration`, required and positive.
    fn duration(&self) -> Result<f64, ScenarioError> {
        self.cx.positive(
            self.need(&self.raw().duration, "duration")?,
            &self.f("duration"),
            Dimension::Time,
        )
    }
    /// `axis`, required.
    fn axis(&self) -> Result<Unit<Vector3<f64>>, ScenarioError> {
        self.cx
            .axis(self.need(&self.raw().axis, "axis")?, &self.f("axis"))
    }
}

/// The segments of `[[segment]]` number k + 1 (a generator gives several).
fn parse_segment(
    cx: &Ctx,
    seg: &Spanned<RawSegment>,
    k: usize,
    seed: u64,
    file: &str,
    g: f64,
    before: &[Segment],
) -> Result<Vec<Segment>, ScenarioError> {
    let s = SegCx {
        cx,
        seg,
        k,
        kind: seg.get_ref().kind.get_ref().as_str(),
    };
    let seed = seed.wrapping_add(k as u64);
    check_fields(&s)?;
    Ok(match s.kind {
        "still" => vec![still_segment(&s)?],
        "rotate" => vec![rotate_segment(&s)?],
        "sine" => vec![sine_segment(&s)?],
        "random" => vec![random_segment(&s, seed)?],
        "six_position" | "tumble" => pose_segments(&s, seed, before)?,
        "trajectory" => vec![trajectory_segment(&s, file, g)?],
        other => {
            return Err(cx.err(
                s.raw().kind.span(),
                &s.f("kind"),
                format!("`{other}`: valid kinds are still, rotate, sine, random, six_position, tumble, trajectory"),
            ))
        }
    })
}

/// The fields each segment kind reads (besides `kind`).
fn fields_of(kind: &str) -> Option<&'static [&'static str]> {
    Some(match kind {
        "still" => &["orientation", "duration"],
        "rotate" => &["axis", "rate", "lever_arm", "duration"],
        "sine" => &["axis", "amplitude", "frequency", "phase", "duration"],
        "random" => &["axis", "psd", "tones", "duration"],
        "six_position" => &["hold", "move"],
        "tumble" => &["hold", "move", "poses"],
        "trajectory" => &["file"],
        _ => return None,
    })
}

/// Refuses a field the segment's kind does not read (a field of another kind would
/// otherwise be ignored without a word: `duration` on a trajectory, whose file sets its
/// length; `orientation` on a rotation).
fn check_fields(s: &SegCx) -> Result<(), ScenarioError> {
    let Some(valid) = fields_of(s.kind) else {
        return Ok(()); // an unknown kind is refused with the valid kinds
    };
    let r = s.raw();
    let present: [(&str, Option<std::ops::Range<usize>>); 14] = [
        ("orientation", r.orientation.as_ref().map(|v| v.span())),
        ("duration", r.duration.as_ref().map(|v| v.span())),
        ("axis", r.axis.as_ref().map(|v| v.span())),
        ("rate", r.rate.as_ref().map(|v| v.span())),
        ("lever_arm", r.lever_arm.as_ref().map(|v| v.span())),
        ("amplitude", r.amplitude.as_ref().map(|v| v.span())),
        ("frequency", r.frequency.as_ref().map(|v| v.span())),
        ("phase", r.phase.as_ref().map(|v| v.span())),
        ("psd", r.psd.as_ref().map(|v| v.span())),
        ("tones", r.tones.as_ref().map(|v| v.span())),
        ("hold", r.hold.as_ref().map(|v| v.span())),
        ("move", r.move_.as_ref().map(|v| v.span())),
        ("poses", r.poses.as_ref().map(|v| v.span())),
        ("file", r.file.as_ref().map(|v| v.span())),
    ];
    for (name, span) in present {
        if let Some(span) = span {
            if !valid.contains(&name) {
                let why = match (s.kind, name) {
                    ("trajectory", "duration") => "; the trajectory file sets the length",
                    ("six_position" | "tumble", "duration") => "; `hold` and `move` set the length",
                    _ => "",
                };
                return Err(s.cx.err(
                    span,
                    &s.f(name),
                    format!(
                        "a `{}` segment has no `{name}` (its fields: {}){why}",
                        s.kind,
                        valid.join(", ")
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// `kind = "still"`: an optional orientation held for the duration.
fn still_segment(s: &SegCx) -> Result<Segment, ScenarioError> {
    let orientation = match &s.raw().orientation {
        Some(o) => {
            let v = s.cx.vec3(o, &s.f("orientation"))?;
            Some(Orientation {
                roll_deg: v.x,
                pitch_deg: v.y,
                yaw_deg: v.z,
            })
        }
        None => None,
    };
    Ok(Segment::Still {
        orientation,
        duration_s: s.duration()?,
    })
}

/// `kind = "rotate"`: constant rate ω about an axis, with an optional lever arm r whose
/// centripetal term ω²·|r| must stay within the acceleration sanity bound.
fn rotate_segment(s: &SegCx) -> Result<Segment, ScenarioError> {
    let r = s.raw();
    let axis = s.axis()?;
    let rate = s.cx.bounded(
        s.need(&r.rate, "rate")?,
        &s.f("rate"),
        Dimension::AngularRate,
        MAX_RATE_RAD_S,
        "rad/s",
    )?;
    let lever = match &r.lever_arm {
        Some(v) => {
            let l = s.cx.vec3(v, &s.f("lever_arm"))?;
            let centripetal = rate * rate * l.norm();
            if centripetal.is_nan() || centripetal > MAX_ABS_ACCEL_MPS2 {
                return Err(s.cx.err(v.span(), &s.f("lever_arm"), format!("ω²·|r| = {centripetal:e} m/s² is beyond the valid range ±{MAX_ABS_ACCEL_MPS2:e} m/s² (about 10⁸ g): shorten the lever arm or lower the rate")));
            }
            l
        }
        None => Vector3::zeros(),
    };
    Ok(Segment::Rotate {
        axis,
        rate_rad_s: rate,
        duration_s: s.duration()?,
        lever_arm_m: lever,
    })
}

/// `kind = "sine"`: a·sin(2π·f·t + φ) along an axis.
fn sine_segment(s: &SegCx) -> Result<Segment, ScenarioError> {
    let r = s.raw();
    let axis = s.axis()?;
    let amplitude_mps2 = s.cx.bounded(
        s.need(&r.amplitude, "amplitude")?,
        &s.f("amplitude"),
        Dimension::Acceleration,
        MAX_ABS_ACCEL_MPS2,
        "m/s²",
    )?;
    let fr = s.need(&r.frequency, "frequency")?;
    let frequency_hz = s.cx.positive(fr, &s.f("frequency"), Dimension::Frequency)?;
    s.cx.bounded(
        fr,
        &s.f("frequency"),
        Dimension::Frequency,
        MAX_FREQUENCY_HZ,
        "Hz",
    )?;
    let phase_rad = match &r.phase {
        Some(p) => s.cx.qty(p, &s.f("phase"), Dimension::Angle)?,
        None => 0.0,
    };
    Ok(Segment::Sine {
        axis,
        amplitude_mps2,
        frequency_hz,
        phase_rad,
        duration_s: s.duration()?,
    })
}

/// `kind = "random"`: a PSD (breakpoints, log–log interpolated) realised as a sum of
/// tones with random phases; their peak must stay within the acceleration sanity bound.
fn random_segment(s: &SegCx, seed: u64) -> Result<Segment, ScenarioError> {
    let r = s.raw();
    let axis = s.axis()?;
    let psd_raw = s.need(&r.psd, "psd")?;
    let mut psd = Vec::new();
    for (fr, lv) in psd_raw.get_ref() {
        let freq = s.cx.positive(fr, &s.f("psd"), Dimension::Frequency)?;
        s.cx.bounded(
            fr,
            &s.f("psd"),
            Dimension::Frequency,
            MAX_FREQUENCY_HZ,
            "Hz",
        )?;
        psd.push((
            freq,
            s.cx.positive(lv, &s.f("psd"), Dimension::AccelerationPsd)?,
        ));
    }
    let n = match &r.tones {
        Some(t) if (8..=4096).contains(t.get_ref()) => *t.get_ref() as usize,
        Some(t) => {
            return Err(s
                .cx
                .err(t.span(), &s.f("tones"), "valid are 8 … 4096 tones"))
        }
        None => 256,
    };
    let tones = random_tones(&psd, n, seed)
        .map_err(|e| s.cx.err(psd_raw.span(), &s.f("psd"), e.to_string()))?;
    let peak: f64 = tones.iter().map(|t| t.1).sum();
    if peak.is_nan() || peak > MAX_ABS_ACCEL_MPS2 {
        return Err(s.cx.err(psd_raw.span(), &s.f("psd"), format!("the tones' peak {peak:e} m/s² is beyond the valid range ±{MAX_ABS_ACCEL_MPS2:e} m/s² (about 10⁸ g): lower the levels")));
    }
    Ok(Segment::Random {
        axis,
        tones,
        duration_s: s.duration()?,
    })
}

/// `kind = "six_position" | "tumble"`: the poses, each held, joined by constant-rate moves
/// (and a move into the first pose from wherever the previous segments left the sensor).
fn pose_segments(s: &SegCx, seed: u64, before: &[Segment]) -> Result<Vec<Segment>, ScenarioError> {
    let r = s.raw();
    let hold =
        s.cx.positive(s.need(&r.hold, "hold")?, &s.f("hold"), Dimension::Time)?;
    let mv = match &r.move_ {
        Some(m) => {
            let x = s.cx.qty(m, &s.f("move"), Dimension::Time)?;
            if !(x.is_finite() && x >= 0.0) {
                return Err(s.cx.err(
                    m.span(),
                    &s.f("move"),
                    format!(
                        "must be 0 s or longer, finite (got `{}`); 0 s jumps between poses",
                        m.get_ref()
                    ),
                ));
            }
            x
        }
        None => 0.0,
    };
    if s.kind == "tumble" {
        let p = s.need(&r.poses, "poses")?;
        if !(2..=10_000).contains(p.get_ref()) {
            return Err(s
                .cx
                .err(p.span(), &s.f("poses"), "valid are 2 … 10000 poses"));
        }
    }
    let poses = generator_poses(s.kind, r, seed);
    let mut out = Vec::new();
    if let Some(first) = poses.first() {
        if let Some(m) = move_between(&attitude_after(before), &first.rotation(), mv) {
            out.push(m);
        }
    }
    out.extend(pose_sequence(&poses, hold, mv));
    Ok(out)
}

/// `kind = "trajectory"`: a trajectory CSV named relative to the scenario file.
fn trajectory_segment(s: &SegCx, file: &str, g: f64) -> Result<Segment, ScenarioError> {
    let name = s.need(&s.raw().file, "file")?;
    let path = Path::new(file)
        .parent()
        .unwrap_or(Path::new("."))
        .join(name.get_ref());
    let body = crate::files::read_to_string_capped(&path, crate::files::TRAJECTORY_LIMIT).map_err(
        |e| {
            s.cx.err(
                name.span(),
                &s.f("file"),
                format!("cannot read {}: {e}", path.display()),
            )
        },
    )?;
    Ok(Segment::Trajectory(parse_trajectory(
        &body,
        &path.display().to_string(),
        g,
    )?))
}
fn generator_poses(kind: &str, r: &RawSegment, seed: u64) -> Vec<Orientation> {
    if kind == "six_position" {
        crate::world::motion::six_position_poses()
    } else {
        crate::world::motion::tumble_poses(
            r.poses.as_ref().map_or(2, |p| *p.get_ref() as usize),
            seed,
        )
    }
}

/// Which columns of a trajectory CSV carry the motion, and in which form.
enum TrajectoryForm {
    /// Specific force in the sensor frame: columns and the scale to m/s².
    Force([usize; 3], f64),
    /// Local-level acceleration (columns, scale) and the attitude as a unit quaternion.
    AccelQuat([usize; 3], f64, [usize; 4]),
    /// Local-level acceleration (columns, scale) and the attitude as roll, pitch, yaw (deg).
    AccelEuler([usize; 3], f64, [usize; 3]),
}

impl TrajectoryForm {
    /// The three columns whose values make the vector (for naming the worst offender).
    fn vector_columns(&self) -> &[usize; 3] {
        match self {
            Self::Force(c, _) | Self::AccelQuat(c, _, _) | Self::AccelEuler(c, _, _) => c,
        }
    }
}

/// A trajectory CSV's header: the column names, the `t_s` column and the motion's form.
struct TrajectoryHeader {
    cols: Vec<String>,
    t_col: usize,
    form: TrajectoryForm,
}

/// Reads a trajectory CSV's header line (1-based line `line`).
fn trajectory_header(
    header: &str,
    line: usize,
    err: &impl Fn(usize, &str, String) -> ScenarioError,
) -> Result<TrajectoryHeader, ScenarioError> {
    let cols: Vec<String> = header.split(',').map(|c| c.trim().to_string()).collect();
    let find = |name: &str| cols.iter().position(|c| c == name);
    let pick3 = |names: [&str; 3]| -> Option<[usize; 3]> {
        Some([find(names[0])?, find(names[1])?, find(names[2])?])
    };
    let t_col = find("t_s").ok_or_else(|| {
        err(
            line,
            "t_s",
            format!("no `t_s` column; found: {}", cols.join(", ")),
        )
    })?;
    let accel = pick3(["ax_mps2", "ay_mps2", "az_mps2"])
        .map(|c| (c, 1.0))
        .or(pick3(["ax_g", "ay_g", "az_g"]).map(|c| (c, STANDARD_GRAVITY_MPS2)));
    let form = if let Some(c) = pick3(["fx_mps2", "fy_mps2", "fz_mps2"]) {
        TrajectoryForm::Force(c, 1.0)
    } else if let Some(c) = pick3(["fx_g", "fy_g", "fz_g"]) {
        TrajectoryForm::Force(c, STANDARD_GRAVITY_MPS2)
    } else if let Some((a, s)) = accel {
        if let (Some(w), Some(x), Some(y), Some(z)) =
            (find("qw"), find("qx"), find("qy"), find("qz"))
        {
            TrajectoryForm::AccelQuat(a, s, [w, x, y, z])
        } else if let Some(e) = pick3(["roll_deg", "pitch_deg", "yaw_deg"]) {
            TrajectoryForm::AccelEuler(a, s, e)
        } else {
            return Err(err(line, "header", format!("acceleration columns need an attitude: qw,qx,qy,qz or roll_deg,pitch_deg,yaw_deg; found: {}", cols.join(", "))));
        }
    } else {
        return Err(err(line, "header", format!("expected fx_g,fy_g,fz_g (or _mps2), or ax_mps2,ay_mps2,az_mps2 (or _g) with an attitude; found: {}", cols.join(", "))));
    };
    Ok(TrajectoryHeader { cols, t_col, form })
}

/// One data row of a trajectory CSV (1-based line `line`, after the row at time `prev`):
/// its time and the specific force in the sensor frame, f_b = Rᵀ·(a_n + (0, 0, g)) for
/// the acceleration forms.
fn trajectory_row(
    h: &TrajectoryHeader,
    row: &str,
    line: usize,
    prev: Option<f64>,
    g: f64,
    err: &impl Fn(usize, &str, String) -> ScenarioError,
) -> Result<(f64, Vector3<f64>), ScenarioError> {
    let cols = &h.cols;
    let cells: Vec<&str> = row.split(',').map(str::trim).collect();
    if cells.len() != cols.len() {
        return Err(err(
            line,
            "row",
            format!("{} cells, the header has {}", cells.len(), cols.len()),
        ));
    }
    // The error of cell `c`, at the cell's own column (1-based, in characters, where its
    // text starts).
    let cell_err = |c: usize, message: String| {
        let start: usize = row.split(',').take(c).map(|p| p.len() + 1).sum();
        let piece = row.split(',').nth(c).unwrap_or("");
        let lead = piece.len() - piece.trim_start().len();
        let mut e = err(line, &cols[c], message);
        e.column = row[..start + lead].chars().count() + 1;
        e
    };
    let num = |c: usize| -> Result<f64, ScenarioError> {
        let v: f64 = cells[c]
            .parse()
            .map_err(|_| cell_err(c, format!("`{}` is not a number", cells[c])))?;
        if !v.is_finite() {
            return Err(cell_err(
                c,
                format!("`{}` is not a finite number", cells[c]),
            ));
        }
        Ok(v)
    };
    let t = num(h.t_col)?;
    match prev {
        None if t != 0.0 => {
            return Err(err(
                line,
                "t_s",
                format!("the first time must be 0 (got {t} s)"),
            ))
        }
        Some(prev) if t <= prev => {
            return Err(err(
                line,
                "t_s",
                format!(
                "time {t} s is not after {prev} s: times must increase strictly (no duplicates)"
            ),
            ))
        }
        _ => {}
    }
    let v3 = |c: [usize; 3], s: f64| -> Result<Vector3<f64>, ScenarioError> {
        Ok(Vector3::new(num(c[0])?, num(c[1])?, num(c[2])?) * s)
    };
    let up_g = Vector3::new(0.0, 0.0, g);
    let f = match &h.form {
        TrajectoryForm::Force(c, s) => v3(*c, *s)?,
        TrajectoryForm::AccelQuat(a, s, q) => {
            let qv = Quaternion::new(num(q[0])?, num(q[1])?, num(q[2])?, num(q[3])?);
            let n = qv.norm();
            if (n - 1.0).abs() > 1e-3 {
                return Err(err(
                    line,
                    "qw",
                    format!(
                        "quaternion norm {n:.6} is not 1 (tolerance 1e-3): give a unit quaternion"
                    ),
                ));
            }
            UnitQuaternion::from_quaternion(qv).inverse() * (v3(*a, *s)? + up_g)
        }
        TrajectoryForm::AccelEuler(a, s, e) => {
            let r = Rotation3::from_euler_angles(
                num(e[0])?.to_radians(),
                num(e[1])?.to_radians(),
                num(e[2])?.to_radians(),
            );
            r.inverse() * (v3(*a, *s)? + up_g)
        }
    };
    if f.norm().is_nan() || f.norm() > MAX_ABS_ACCEL_MPS2 {
        let worst = h
            .form
            .vector_columns()
            .iter()
            .copied()
            .max_by(|&x, &y| {
                let v = |i: usize| cells[i].parse::<f64>().map_or(f64::INFINITY, f64::abs);
                v(x).total_cmp(&v(y))
            })
            .expect("three columns");
        return Err(cell_err(worst, format!("specific force {:e} m/s² is beyond the valid range ±{MAX_ABS_ACCEL_MPS2:e} m/s² (about 10⁸ g): a unit mistake?", f.norm())));
    }
    Ok((t, f))
}

/// Reads a trajectory CSV (see the module docs); `g` is local gravity for the
/// acceleration + attitude form.
pub fn parse_trajectory(text: &str, file: &str, g: f64) -> Result<Trajectory, ScenarioError> {
    let err = |line: usize, field: &str, message: String| ScenarioError {
        file: file.into(),
        line,
        column: 1,
        field: field.into(),
        message,
    };
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let (hline, header) = lines.next().ok_or_else(|| {
        err(
            1,
            "header",
            "empty file: expected a header such as t_s,fx_g,fy_g,fz_g".into(),
        )
    })?;
    let h = trajectory_header(header, hline + 1, &err)?;
    let mut t_s = Vec::new();
    let mut f_mps2 = Vec::new();
    for (k, row) in lines {
        let line = k + 1;
        let (t, f) = trajectory_row(&h, row, line, t_s.last().copied(), g, &err)?;
        t_s.push(t);
        f_mps2.push(f);
    }
    if t_s.len() < 2 {
        return Err(err(
            hline + 1,
            "rows",
            "a trajectory needs at least two rows".into(),
        ));
    }
    Ok(Trajectory { t_s, f_mps2 })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::scenario::Scenario;

    #[test]
    fn example_tumble_never_jumps() {
        // 30 s level, then 12 poses with 2 s moves: between successive 10 ms samples the
        // specific force turns by at most (largest rate)·10 ms, ≤ π/(2 s)·10 ms·g
        // (a move is at most 180° in 2 s); the old start jumped 0.4 g at t = 30 s.
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../examples/scenarios/tumble.toml"
        ))
        .unwrap();
        let g = 9.81;
        let m = parse_scenario(&text, "tumble.toml", g).unwrap();
        let dt = 0.01;
        let n = (m.duration_s() / dt) as usize;
        let mut prev = m.specific_force_mps2(0.0);
        let mut worst = 0.0f64;
        for k in 1..n {
            let f = m.specific_force_mps2(k as f64 * dt);
            worst = worst.max((f - prev).norm());
            prev = f;
        }
        assert!(
            worst <= g * std::f64::consts::PI / 2.0 * dt * (1.0 + 1e-9),
            "{worst}"
        );
    }

    const G: f64 = 9.81;

    #[test]
    fn a_full_scenario_parses() {
        let text = r#"
seed = 3
[[segment]]
kind = "still"
orientation = [0, 0, 0]
duration = "2 s"
[[segment]]
kind = "rotate"
axis = [1, 0, 0]
rate = "90 deg/s"
duration = "1 s"
[[segment]]
kind = "sine"
axis = [0, 0, 1]
amplitude = "0.5 g"
frequency = "50 Hz"
duration = "1 s"
[[segment]]
kind = "random"
axis = [0, 0, 1]
psd = [["20 Hz", "0.01 g^2/Hz"], ["200 Hz", "0.01 g^2/Hz"]]
duration = "1 s"
[[segment]]
kind = "tumble"
poses = 6
hold = "1 s"
move = "1 s"
"#;
        let m = parse_scenario(text, "s.toml", G).unwrap();
        // Tumble: a 1 s move from where the rotation left the sensor to the first pose,
        // then 6 holds and 5 moves.
        assert!((m.duration_s() - (2.0 + 1.0 + 1.0 + 1.0 + 1.0 + 6.0 + 5.0)).abs() < 1e-9);
        // after rotating 90° about x from level, y points down: f = (0, −g, 0)·… sign by rotation
        let f = m.specific_force_mps2(3.0 - 1e-9);
        assert!((f.norm() - G).abs() < 1e-6 && f.z.abs() < 1e-6);
    }

    #[test]
    fn errors_name_line_and_field() {
        let e = parse_scenario("[[segment]]\nkind = \"rotate\"\naxis = [1, 0, 0]\nrate = \"90 Hz\"\nduration = \"1 s\"\n", "s.toml", G).unwrap_err();
        assert_eq!((e.line, e.field.as_str()), (4, "segment[1].rate"));
        assert!(e.message.contains("angular rate"));
        let e = parse_scenario(
            "[[segment]]\nkind = \"spin\"\nduration = \"1 s\"\n",
            "s.toml",
            G,
        )
        .unwrap_err();
        assert_eq!(e.line, 2);
        let e = parse_scenario(
            "[[segment]]\nkind = \"still\"\nduration = \"-1 s\"\n",
            "s.toml",
            G,
        )
        .unwrap_err();
        assert_eq!(e.line, 3);
        let e = parse_scenario("[[segment]]\nkind = \"sine\"\naxis = [0, 0, 0]\namplitude = \"1 g\"\nfrequency = \"1 Hz\"\nduration = \"1 s\"\n", "s.toml", G).unwrap_err();
        assert_eq!(e.line, 3);
    }

    #[test]
    fn a_field_of_another_kind_is_refused_with_its_line() {
        // Each a field the segment's kind would ignore: the line of that field, its name,
        // and the kind's own fields in the message.
        let cases = [
            (
                "[[segment]]\nkind = \"trajectory\"\nfile = \"t.csv\"\nduration = \"5 s\"\n",
                4,
                "segment[1].duration",
                "the trajectory file sets the length",
            ),
            (
                "[[segment]]\nkind = \"still\"\nduration = \"1 s\"\n[[segment]]\nkind = \"rotate\"\naxis = [0, 0, 1]\nrate = \"10 deg/s\"\norientation = [0, 90, 0]\nduration = \"1 s\"\n",
                8,
                "segment[2].orientation",
                "axis, rate, lever_arm, duration",
            ),
            (
                "[[segment]]\nkind = \"still\"\namplitude = \"1 g\"\nduration = \"1 s\"\n",
                3,
                "segment[1].amplitude",
                "orientation, duration",
            ),
            (
                "[[segment]]\nkind = \"six_position\"\nhold = \"1 s\"\nduration = \"1 s\"\n",
                4,
                "segment[1].duration",
                "`hold` and `move` set the length",
            ),
        ];
        for (text, line, field, says) in cases {
            let e = parse_scenario(text, "s.toml", G).unwrap_err();
            assert_eq!((e.line, e.field.as_str()), (line, field), "{text}");
            assert!(e.message.contains(says), "{}", e.message);
        }
        // docs/SCENARIOS.md's example, every kind with every field, passes (all but its
        // trajectory, whose CSV it does not ship).
        let doc = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../docs/SCENARIOS.md"
        ))
        .unwrap();
        let block = doc.split("```toml\n").nth(1).unwrap();
        let block = block.split("```").next().unwrap();
        let cut = block.find("[[segment]]\nkind = \"trajectory\"").unwrap();
        let m = parse_scenario(&block[..cut], "SCENARIOS.md", G);
        assert!(m.is_ok(), "{:?}", m.err());
    }

    #[test]
    fn trajectory_with_a_byte_order_mark_reads_as_without() {
        let plain = "t_s,fx_g,fy_g,fz_g\n0,0,0,1\n1,0,0,1\n";
        let a = parse_trajectory(plain, "a.csv", G).unwrap();
        let b = parse_trajectory(&format!("\u{feff}{plain}"), "b.csv", G).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn out_of_range_motion_is_refused_with_its_field() {
        let seg = |body: &str| parse_scenario(&format!("[[segment]]\n{body}"), "s.toml", G);
        let e = seg(
            "kind = \"rotate\"\naxis = [0, 0, 1]\nrate = \"1e308 rad/s\"\nduration = \"1 s\"\n",
        )
        .unwrap_err();
        assert_eq!((e.line, e.field.as_str()), (4, "segment[1].rate"));
        let e = seg("kind = \"tumble\"\nposes = 4\nhold = \"1 s\"\nmove = \"-2 s\"\n").unwrap_err();
        assert_eq!((e.line, e.field.as_str()), (5, "segment[1].move"));
        assert!(e.message.contains("0 s or longer"), "{}", e.message);
        let e =
            parse_trajectory("t_s,fx_g,fy_g,fz_g\n0,0,0,1\n1,0,1e308,1\n", "t.csv", G).unwrap_err();
        assert_eq!((e.line, e.field.as_str()), (3, "fy_g"));
        // Within the bounds: accepted.
        assert!(seg(
            "kind = \"rotate\"\naxis = [0, 0, 1]\nrate = \"1000 rad/s\"\nduration = \"1 s\"\n"
        )
        .is_ok());
    }

    #[test]
    fn trajectory_forms_agree() {
        // Level and still: f = (0, 0, g) in all three forms.
        let a = parse_trajectory(
            "t_s,fx_mps2,fy_mps2,fz_mps2\n0,0,0,9.81\n1,0,0,9.81\n",
            "a.csv",
            G,
        )
        .unwrap();
        let b = parse_trajectory(
            "t_s,ax_mps2,ay_mps2,az_mps2,qw,qx,qy,qz\n0,0,0,0,1,0,0,0\n1,0,0,0,1,0,0,0\n",
            "b.csv",
            G,
        )
        .unwrap();
        let c = parse_trajectory(
            "t_s,ax_g,ay_g,az_g,roll_deg,pitch_deg,yaw_deg\n0,0,0,0,0,0,30\n1,0,0,0,0,0,30\n",
            "c.csv",
            G,
        )
        .unwrap();
        for tr in [a, b, c] {
            assert!((tr.f_mps2[1] - Vector3::new(0.0, 0.0, G)).norm() < 1e-12);
        }
    }

    #[test]
    fn trajectory_errors_have_lines() {
        let bad = |t: &str| parse_trajectory(t, "t.csv", G).unwrap_err();
        assert_eq!(bad("t_s,fx_g,fy_g,fz_g\n0,0,0,1\n0,0,0,1\n").line, 3);
        assert_eq!(bad("t_s,fx_g,fy_g,fz_g\n0,0,0,1\n1,0,nan,1\n").line, 3);
        assert!(bad("t_s,fx_g,fy_g\n0,0,0\n").message.contains("expected"));
        assert_eq!(
            bad("t_s,ax_g,ay_g,az_g,qw,qx,qy,qz\n0,0,0,0,1,0,0,0\n1,0,0,0,0.9,0,0,0\n").line,
            3
        );
        assert_eq!(bad("t_s,fx_g,fy_g,fz_g\n0,0,0,1\n2,0,0,1,5\n").line, 3);
        // A cell's error points at the cell: `nan` in fy_g starts at column 5 of `1,0,nan,1`,
        // and at 7 with spaces after the commas.
        let e = bad("t_s,fx_g,fy_g,fz_g\n0,0,0,1\n1,0,nan,1\n");
        assert_eq!((e.line, e.column, e.field.as_str()), (3, 5, "fy_g"));
        let e = bad("t_s,fx_g,fy_g,fz_g\n0,0,0,1\n1, 0, x, 1\n");
        assert_eq!((e.column, e.field.as_str()), (7, "fy_g"));
    }
}
