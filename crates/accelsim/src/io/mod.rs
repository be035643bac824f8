//! Files — where samples leave and enter the library.
//!
//! Writers ([`output`]) store a stream of samples as CSV (shortest round-trip decimal, so
//! reading back gives the same `f64` bits) or NPY (NumPy format 1.0, little-endian `<f8`,
//! C order, one row per sample), and commit a file whole or not at all. Readers
//! ([`recording`]) turn a recording's values into specific force in m/s²: a = v·s, with s
//! the scale of the column's unit (`_g`: s = g₀ = 9.80665 m/s², CGPM 1901; `_mps2`: 1;
//! raw counts: s = g₀/counts-per-g). [`crate::model::decode`] decodes ADC counts through a
//! part's own model (the paper's eq. (4)).

mod decimal;
pub mod output;
pub mod recording;
