//! The part model: datasheet figures to SI parameters, instances and the sensor equations.
//!
//! The general sensor equation, per axis i (the paper's (1)–(3) generalised; docs/MODEL.md):
//! a_i = (1 + K_i)·(f_i + Σ_j N_ij·f_j) + b_i + w_i, with scale error K, misalignment and
//! cross-axis matrix N, bias b and noise w, all in SI. [`params`] derives each coefficient
//! from a spec's figures (S. Gurynenko's derivation from the ADXL335 datasheet, and the
//! datasheet convention), [`part`] draws one physical instance, [`equations`] evaluates the
//! equations, [`decode`] inverts the output stage (the paper's eq. (4)), [`odr`] selects a
//! digital part's output data rate.

pub mod decode;
pub mod derivation_report;
pub mod equations;
pub mod odr;
pub mod params;
pub mod part;
