//! The sensor equations: the paper's (1), (2), (3) literally, and the general form.
//!
//! All functions are unit-agnostic: inputs, biases and noise samples must share one
//! acceleration unit (accelsim passes m/s²); N, k and ΔK/K are pure numbers.
//!
//! Equation (1), single axis, one cross axis (the paper's reference \[9\]):
//!
//! ```text
//! a = (a_i + N·a_i + B + k_c·a_c + ν) · (1 + ΔK/K)
//! ```
//!
//! Equation (2), single axis with two cross axes, **as printed** (k multiplies a_i):
//!
//! ```text
//! a = (a_i + N_xy·a_xy + N_xz·a_xz + B + k_xy·a_i + k_xz·a_i + ν) · (1 + ΔK/K)
//! ```
//!
//! Equation (3), three axes (row x shown; y and z by permutation), with a_xy read as the
//! y input seen by the x axis, i.e. a_xy = a_y:
//!
//! ```text
//! a_x = (a_x + N_xy·a_y + N_xz·a_z + B_x + k_xy·a_y + k_xz·a_z + ν_x) · (1 + ΔK_x/K)
//! ```
//!
//! General form (DESIGN.md), which is (3) plus a per-axis nonlinearity:
//!
//! ```text
//! u = f + C·f + n ∘ (f ∘ f) + B + w,      C = N + k (zero diagonal)
//! y = (1 + s) ∘ u,                          s = ΔK/K per axis
//! ```
//!
//! With n = 0 the general form equals (3) exactly; (3) with one input reduces to (1) and
//! (2) as the tests show. Printed (2) differs from row x of (3) in its k terms (k·a_i
//! against k·a_y, k·a_z): we implement both as printed and say so in
//! docs/PAPER-REPRODUCTION.md.

use nalgebra::{Matrix3, Vector3};

/// Which equation the engine evaluates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ModelForm {
    /// Paper eq. (1) per axis; the cross axis of x is y, of y is z, of z is x.
    Eq1,
    /// Paper eq. (2) per axis as printed (k·a_i); a_xy, a_xz are the other two axes.
    Eq2,
    /// Paper eq. (3).
    Eq3,
    /// General form (eq. (3) plus nonlinearity), the default.
    #[default]
    General,
}

impl std::str::FromStr for ModelForm {
    type Err = String;
    /// The name used by the CLI and the Python package; the error lists the valid names.
    fn from_str(text: &str) -> Result<Self, String> {
        match text {
            "eq1" => Ok(ModelForm::Eq1),
            "eq2" => Ok(ModelForm::Eq2),
            "eq3" => Ok(ModelForm::Eq3),
            "general" => Ok(ModelForm::General),
            _ => Err("valid are eq1, eq2, eq3, general".into()),
        }
    }
}

impl ModelForm {
    /// Name as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            ModelForm::Eq1 => "eq1",
            ModelForm::Eq2 => "eq2",
            ModelForm::Eq3 => "eq3",
            ModelForm::General => "general",
        }
    }
}

/// Coefficients of eq. (1).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Eq1 {
    /// Misalignment sensitivity N (rad).
    pub n: f64,
    /// Zero bias B.
    pub b: f64,
    /// Cross-axis sensitivity k_c.
    pub k_c: f64,
    /// Relative scale-factor error ΔK/K.
    pub dk_over_k: f64,
}

/// Paper eq. (1): `a = (a_i + N·a_i + B + k_c·a_c + ν)·(1 + ΔK/K)`.
pub fn eq1(a_i: f64, a_c: f64, nu: f64, c: &Eq1) -> f64 {
    (a_i + c.n * a_i + c.b + c.k_c * a_c + nu) * (1.0 + c.dk_over_k)
}

/// Coefficients of eq. (2).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Eq2 {
    /// Misalignment toward the first cross axis, N_xy (rad).
    pub n_xy: f64,
    /// Misalignment toward the second cross axis, N_xz (rad).
    pub n_xz: f64,
    /// Zero bias B.
    pub b: f64,
    /// Cross-axis coefficient k_xy.
    pub k_xy: f64,
    /// Cross-axis coefficient k_xz.
    pub k_xz: f64,
    /// Relative scale-factor error ΔK/K.
    pub dk_over_k: f64,
}

/// Paper eq. (2), as printed:
/// `a = (a_i + N_xy·a_xy + N_xz·a_xz + B + k_xy·a_i + k_xz·a_i + ν)·(1 + ΔK/K)`.
pub fn eq2(a_i: f64, a_xy: f64, a_xz: f64, nu: f64, c: &Eq2) -> f64 {
    (a_i + c.n_xy * a_xy + c.n_xz * a_xz + c.b + c.k_xy * a_i + c.k_xz * a_i + nu)
        * (1.0 + c.dk_over_k)
}

/// Coefficients of eq. (3) and of the general form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coefficients {
    /// Misalignment N_ij (rad), zero diagonal: row i is the sensing axis, column j the input.
    pub n: Matrix3<f64>,
    /// Cross-axis k_ij, zero diagonal.
    pub k: Matrix3<f64>,
    /// Zero bias B_i.
    pub b: Vector3<f64>,
    /// Relative scale-factor error ΔK_i/K.
    pub dk_over_k: Vector3<f64>,
    /// Quadratic nonlinearity n_i (1/acceleration): adds n_i·f_i². Zero in eq. (3).
    pub quadratic: Vector3<f64>,
}

impl Default for Coefficients {
    fn default() -> Self {
        Coefficients {
            n: Matrix3::zeros(),
            k: Matrix3::zeros(),
            b: Vector3::zeros(),
            dk_over_k: Vector3::zeros(),
            quadratic: Vector3::zeros(),
        }
    }
}

/// Paper eq. (3), literally, row by row (the nonlinearity is ignored).
pub fn eq3(a: &Vector3<f64>, nu: &Vector3<f64>, c: &Coefficients) -> Vector3<f64> {
    let row = |i: usize, j: usize, l: usize| {
        (a[i]
            + c.n[(i, j)] * a[j]
            + c.n[(i, l)] * a[l]
            + c.b[i]
            + c.k[(i, j)] * a[j]
            + c.k[(i, l)] * a[l]
            + nu[i])
            * (1.0 + c.dk_over_k[i])
    };
    Vector3::new(row(0, 1, 2), row(1, 0, 2), row(2, 0, 1))
}

/// The general form: `y = (1 + s) ∘ (f + C·f + n ∘ f∘f + B + w)`, C = N + k.
#[inline]
pub fn general(f: &Vector3<f64>, w: &Vector3<f64>, c: &Coefficients) -> Vector3<f64> {
    Prepared::new(c).general(f, w)
}

/// [`Coefficients`] with the sums the general form needs precomputed once per run
/// (C = N + k and 1 + ΔK/K), for the engine's inner loop. Gives the same bits as
/// [`general`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prepared {
    /// C = N + k.
    pub coupling: Matrix3<f64>,
    /// Quadratic coefficients n.
    pub quadratic: Vector3<f64>,
    /// Bias B.
    pub b: Vector3<f64>,
    /// 1 + ΔK/K.
    pub scale: Vector3<f64>,
}

impl Prepared {
    /// Precomputes from `c`.
    pub fn new(c: &Coefficients) -> Prepared {
        Prepared {
            coupling: c.n + c.k,
            quadratic: c.quadratic,
            b: c.b,
            scale: c.dk_over_k.add_scalar(1.0),
        }
    }

    /// The general form with an extra relative scale error `ds` (e.g. s_T·ΔT).
    #[inline(always)]
    pub fn general_scaled(
        &self,
        f: &Vector3<f64>,
        w: &Vector3<f64>,
        ds: &Vector3<f64>,
    ) -> Vector3<f64> {
        let u =
            f + self.coupling * f + self.quadratic.component_mul(&f.component_mul(f)) + self.b + w;
        u.component_mul(&(self.scale + ds))
    }

    /// The general form with precomputed sums.
    #[inline(always)]
    pub fn general(&self, f: &Vector3<f64>, w: &Vector3<f64>) -> Vector3<f64> {
        let u =
            f + self.coupling * f + self.quadratic.component_mul(&f.component_mul(f)) + self.b + w;
        u.component_mul(&self.scale)
    }
}

/// Evaluates `form` for a three-axis input (eq. (1)/(2) applied per axis, see [`ModelForm`]).
#[inline]
pub fn evaluate(
    form: ModelForm,
    f: &Vector3<f64>,
    w: &Vector3<f64>,
    c: &Coefficients,
) -> Vector3<f64> {
    match form {
        ModelForm::General => general(f, w, c),
        ModelForm::Eq3 => eq3(f, w, c),
        ModelForm::Eq1 => Vector3::from_fn(|i, _| {
            let j = (i + 1) % 3;
            let e = Eq1 {
                n: 0.0,
                b: c.b[i],
                k_c: c.n[(i, j)] + c.k[(i, j)],
                dk_over_k: c.dk_over_k[i],
            };
            eq1(f[i], f[j], w[i], &e)
        }),
        ModelForm::Eq2 => Vector3::from_fn(|i, _| {
            let (j, l) = ((i + 1) % 3, (i + 2) % 3);
            let e = Eq2 {
                n_xy: c.n[(i, j)],
                n_xz: c.n[(i, l)],
                b: c.b[i],
                k_xy: c.k[(i, j)],
                k_xz: c.k[(i, l)],
                dk_over_k: c.dk_over_k[i],
            };
            eq2(f[i], f[j], f[l], w[i], &e)
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn paper_like() -> Coefficients {
        let off = |v: f64| Matrix3::from_fn(|i, j| if i == j { 0.0 } else { v });
        Coefficients {
            n: off(0.1_f64.to_radians()),
            k: off(0.072),
            b: Vector3::new(0.72, 0.72, 1.44),
            dk_over_k: Vector3::repeat(0.2),
            quadratic: Vector3::zeros(),
        }
    }

    #[test]
    fn eq1_by_hand() {
        // (2 + 0.01·2 + 0.5 + 0.1·3 + 0.04)·(1 + 0.2) = 2.86·1.2 = 3.432
        let c = Eq1 {
            n: 0.01,
            b: 0.5,
            k_c: 0.1,
            dk_over_k: 0.2,
        };
        assert!((eq1(2.0, 3.0, 0.04, &c) - 3.432).abs() < 1e-12);
    }

    #[test]
    fn eq2_by_hand_as_printed() {
        // (1 + 0.01·2 + 0.02·3 + 0.5 + 0.1·1 + 0.2·1 + 0)·1.1 = 1.88·1.1 = 2.068
        let c = Eq2 {
            n_xy: 0.01,
            n_xz: 0.02,
            b: 0.5,
            k_xy: 0.1,
            k_xz: 0.2,
            dk_over_k: 0.1,
        };
        assert!((eq2(1.0, 2.0, 3.0, 0.0, &c) - 2.068).abs() < 1e-12);
    }

    #[test]
    fn eq3_paper_values_by_hand_in_g() {
        // Still, z up, 1 g on z, no noise, the paper's listed coefficients (units: g):
        // x: (0 + N·0 + N·1 + 0.72 + k·0 + k·1)·1.2 = (0.00174533 + 0.72 + 0.072)·1.2
        // z: (1 + 0 + 0 + 1.44 + 0 + 0)·1.2 = 2.928
        let y = eq3(
            &Vector3::new(0.0, 0.0, 1.0),
            &Vector3::zeros(),
            &paper_like(),
        );
        let x = (0.1_f64.to_radians() + 0.72 + 0.072) * 1.2;
        assert!((y[0] - x).abs() < 1e-12 && (y[1] - x).abs() < 1e-12);
        assert!((y[2] - 2.928).abs() < 1e-12);
    }

    #[test]
    fn eq3_term_by_term() {
        // Each coefficient alone, with a = (1, 2, 3), changes only its own term.
        let a = Vector3::new(1.0, 2.0, 3.0);
        let mut c = Coefficients::default();
        assert_eq!(eq3(&a, &Vector3::zeros(), &c), a);
        c.n[(0, 2)] = 0.1; // N_xz·a_z
        assert!((eq3(&a, &Vector3::zeros(), &c)[0] - 1.3).abs() < 1e-12);
        c = Coefficients::default();
        c.k[(1, 0)] = 0.5; // k_yx·a_x
        assert!((eq3(&a, &Vector3::zeros(), &c)[1] - 2.5).abs() < 1e-12);
        c = Coefficients::default();
        c.b[2] = 0.25;
        c.dk_over_k[2] = -0.5; // (3 + 0.25)·0.5
        assert!((eq3(&a, &Vector3::zeros(), &c)[2] - 1.625).abs() < 1e-12);
        c = Coefficients::default();
        let nu = Vector3::new(0.0, 0.0, 0.01);
        assert!((eq3(&a, &nu, &c)[2] - 3.01).abs() < 1e-12);
    }

    #[test]
    fn eq3_reduces_to_one_axis_eq1() {
        // One input axis (a_y = a_z = 0): row x of (3) is eq. (1) with N = k_c = 0.
        let c = paper_like();
        let y = eq3(
            &Vector3::new(0.7, 0.0, 0.0),
            &Vector3::new(0.001, 0.0, 0.0),
            &c,
        );
        let e = Eq1 {
            n: 0.0,
            b: 0.72,
            k_c: 0.0,
            dk_over_k: 0.2,
        };
        assert!((y[0] - eq1(0.7, 0.0, 0.001, &e)).abs() < 1e-12);
    }

    #[test]
    fn eq3_reduces_to_two_axes() {
        // Two axes (a_z = 0): row x of (3) is eq. (1) with k_c = N_xy + k_xy and a_c = a_y.
        let c = paper_like();
        let y = eq3(&Vector3::new(0.7, -0.4, 0.0), &Vector3::zeros(), &c);
        let e = Eq1 {
            n: 0.0,
            b: 0.72,
            k_c: c.n[(0, 1)] + c.k[(0, 1)],
            dk_over_k: 0.2,
        };
        assert!((y[0] - eq1(0.7, -0.4, 0.0, &e)).abs() < 1e-12);
    }

    #[test]
    fn eq2_equals_eq3_row_without_cross_axis() {
        let mut c = paper_like();
        c.k = Matrix3::zeros();
        let a = Vector3::new(0.3, -0.2, 0.9);
        let y = eq3(&a, &Vector3::zeros(), &c);
        let e = Eq2 {
            n_xy: c.n[(0, 1)],
            n_xz: c.n[(0, 2)],
            b: 0.72,
            k_xy: 0.0,
            k_xz: 0.0,
            dk_over_k: 0.2,
        };
        assert!((y[0] - eq2(0.3, -0.2, 0.9, 0.0, &e)).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn general_reduces_to_eq3(
            f in prop::array::uniform3(-50.0..50.0f64),
            w in prop::array::uniform3(-0.1..0.1f64),
            b in prop::array::uniform3(-5.0..5.0f64),
            s in prop::array::uniform3(-0.2..0.2f64),
            off in prop::array::uniform6(-0.05..0.05f64),
            offk in prop::array::uniform6(-0.05..0.05f64),
        ) {
            let place = |v: [f64; 6]| Matrix3::new(0.0, v[0], v[1], v[2], 0.0, v[3], v[4], v[5], 0.0);
            let c = Coefficients {
                n: place(off), k: place(offk), b: b.into(), dk_over_k: s.into(), quadratic: Vector3::zeros(),
            };
            let (f, w) = (Vector3::from(f), Vector3::from(w));
            let d = general(&f, &w, &c) - eq3(&f, &w, &c);
            prop_assert!(d.amax() <= 1e-12 * (1.0 + f.amax()));
        }
    }
}
