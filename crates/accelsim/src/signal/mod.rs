//! The signal chain and the streaming simulator.
//!
//! Per sample: the sensor equation's output plus noise — white noise of one-sided density
//! ν drawn as σ = ν·√(f_s/2) per sample (the variance of a one-sided PSD ν² over 0 … f_s/2;
//! [`sim`]), slow processes discretised
//! exactly (Gauss–Markov x_{k+1} = e^{−Δt/τ}·x_k + σ√(1 − e^{−2Δt/τ})·w_k) — then the
//! output filter (first-order RC y_{k+1} = e^{−Δt/τ_c}·y_k + (1 − e^{−Δt/τ_c})·u_k, or an
//! n-pole Butterworth sampled exactly), saturation and the output stage (volts, counts,
//! codes). [`noise`] holds the processes, [`chain`] the stages, [`lowpass`] the filters,
//! [`sim`] the engine that streams samples into a caller's buffer.

pub mod chain;
pub mod draws;
pub mod lowpass;
pub mod noise;
pub mod normals;
pub(crate) mod onepole;
pub mod sim;
pub(crate) mod wide;
