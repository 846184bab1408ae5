//! The figures the paper's claims are about.

use super::model::{Cooperation, Mode};
use super::scenario::Run;

/// Summary of one run over a time window.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Summary {
    /// Mean |θ_H − θ_S| (rad).
    pub mean_driver_error: f64,
    /// Mean |θ_A − θ_S| (rad).
    pub mean_automation_error: f64,
    /// RMS of τ_T (N·m).
    pub rms_tau_t: f64,
    /// B_A at the start and end, and its min and max.
    pub b_a: [f64; 4],
    /// K_A at the start and end, and its min and max.
    pub k_a: [f64; 4],
    /// The largest ‖F‖.
    pub max_error: f64,
    /// Median and largest time per update (s).
    pub update_time: [f64; 2],
    /// Whether every value stayed finite.
    pub finite: bool,
}

fn span(v: impl Iterator<Item = f64> + Clone) -> [f64; 4] {
    let first = v.clone().next().unwrap_or(f64::NAN);
    let last = v.clone().last().unwrap_or(f64::NAN);
    let min = v.clone().fold(f64::INFINITY, f64::min);
    let max = v.fold(f64::NEG_INFINITY, f64::max);
    [first, last, min, max]
}

/// Summarises rows with `from ≤ t < to`.
pub fn summarize(run: &Run, k_t: f64, rho: f64, from: f64, to: f64) -> Summary {
    let rows: Vec<usize> = (0..run.t.len())
        .filter(|&k| run.t[k] >= from && run.t[k] < to)
        .collect();
    let n = rows.len().max(1) as f64;
    let mean = |f: &dyn Fn(usize) -> f64| rows.iter().map(|&k| f(k)).sum::<f64>() / n;
    let mut times: Vec<f64> = rows.iter().map(|&k| run.update_time[k]).collect();
    times.sort_by(|a, b| a.total_cmp(b));
    let finite = rows.iter().all(|&k| {
        run.x[k].iter().chain(&run.u[k]).all(|v| v.is_finite()) && run.error[k].is_finite()
    });
    Summary {
        mean_driver_error: mean(&|k| (run.w[k][0] - run.x[k][2]).abs()),
        mean_automation_error: mean(&|k| (run.w[k][2] - run.x[k][2]).abs()),
        rms_tau_t: mean(&|k| run.torques(k, k_t, rho)[2].powi(2)).sqrt(),
        b_a: span(rows.iter().map(|&k| run.x[k][6])),
        k_a: span(rows.iter().map(|&k| run.x[k][7])),
        max_error: rows.iter().map(|&k| run.error[k]).fold(0.0, f64::max),
        update_time: [
            times.get(times.len() / 2).copied().unwrap_or(0.0),
            times.last().copied().unwrap_or(0.0),
        ],
        finite: finite && run.failure.is_none(),
    }
}

/// One of the paper's claims, checked on the runs.
#[derive(Debug, Clone, PartialEq)]
pub struct Claim {
    /// What is claimed.
    pub text: String,
    /// Whether it holds.
    pub holds: bool,
}

fn claim(text: impl Into<String>, holds: bool) -> Claim {
    Claim {
        text: text.into(),
        holds,
    }
}

/// The claims (HAPTIC_SPEC.md, "What the flagship example must show") for one mode's runs.
pub fn claims(
    mode: Mode,
    cooperation: Cooperation,
    adaptive: &Summary,
    fixed: &Summary,
) -> Vec<Claim> {
    let mut v = vec![claim(
        "adaptive run finite and complete",
        adaptive.finite && fixed.finite,
    )];
    match mode {
        Mode::Autopilot => {
            v.push(claim(
                format!(
                    "B_A and K_A fall below their start (min {:.3} < {:.3}, {:.3} < {:.3})",
                    adaptive.b_a[2], adaptive.b_a[0], adaptive.k_a[2], adaptive.k_a[0]
                ),
                adaptive.b_a[2] < adaptive.b_a[0] && adaptive.k_a[2] < adaptive.k_a[0],
            ));
            v.push(claim(
                format!(
                    "RMS τ_T adaptive {:.4} < non-adaptive {:.4}",
                    adaptive.rms_tau_t, fixed.rms_tau_t
                ),
                adaptive.rms_tau_t < fixed.rms_tau_t,
            ));
            if cooperation == Cooperation::Uncooperative {
                v.push(claim(
                    format!(
                        "mean |θ_H − θ_S| adaptive {:.4} far below non-adaptive {:.4}",
                        adaptive.mean_driver_error, fixed.mean_driver_error
                    ),
                    adaptive.mean_driver_error < 0.1 * fixed.mean_driver_error,
                ));
            }
        }
        Mode::ActiveSafety => {
            v.push(claim(
                format!(
                    "K_A peaks above its start ({:.3} > {:.3})",
                    adaptive.k_a[3], adaptive.k_a[0]
                ),
                adaptive.k_a[3] > adaptive.k_a[0],
            ));
            v.push(claim(
                format!(
                    "mean |θ_A − θ_S| adaptive {:.4} < non-adaptive {:.4}",
                    adaptive.mean_automation_error, fixed.mean_automation_error
                ),
                adaptive.mean_automation_error < fixed.mean_automation_error,
            ));
            if cooperation == Cooperation::Uncooperative {
                v.push(claim(
                    format!(
                        "RMS τ_T adaptive {:.4} > non-adaptive {:.4} (the automation fights)",
                        adaptive.rms_tau_t, fixed.rms_tau_t
                    ),
                    adaptive.rms_tau_t > fixed.rms_tau_t,
                ));
            }
        }
    }
    v
}
