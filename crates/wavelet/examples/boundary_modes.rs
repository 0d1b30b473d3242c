//! Prints the numbers quoted in docs/wavelet.md: the τ = 4 degeneracy, the newest-sample weights of each
//! boundary mode, and the white-noise behaviour of the paper-mode estimator per mode.
//!
//! `cargo run -p rtkwave-wavelet --example boundary_modes --release`

use rtkwave_wavelet::{newest_sample_weights, EstimatorConfig, EstimatorMode, Mode, SlidingEstimator, Wavelet};

const MODES: [Mode; 6] =
    [Mode::Periodization, Mode::Reflect, Mode::Symmetric, Mode::Smooth, Mode::Constant, Mode::Zero];

/// Deterministic standard normal samples (xorshift64* + Box–Muller).
struct Gauss(u64);
impl Gauss {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn next(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

fn main() -> Result<(), rtkwave_wavelet::WaveletError> {
    // 1. τ = 4 degeneracy on the METHOD-NOTES reference signal.
    let x = [
        0.0031,
        0.0019803398874989487,
        0.013455705045849463,
        0.02168033988749895,
        0.016721130325903073,
        0.019200000000000002,
        0.022921130325903073,
        0.010080339887498947,
    ];
    println!("## tau = 4, bior3.5, periodization, paper mode");
    println!("k | finest |d| | lambda | zeroed | estimate | (x[k-1]+x[k])/2");
    let mut est = SlidingEstimator::new(EstimatorConfig::paper(Wavelet::new("bior3.5")?, 4))?;
    for (k, &v) in x.iter().enumerate() {
        if let Some(e) = est.push(v) {
            let s = est.last_summary().unwrap_or_else(|| unreachable!());
            println!(
                "{k} | {:.6} | {:.6} | {}/{} | {:.15} | {:.15}",
                s.sigma_finest * 0.6745 * 2.0,
                s.lambda_finest,
                s.zeroed_finest,
                s.count_finest,
                e,
                0.5 * (x[k - 1] + x[k])
            );
        }
    }

    // 2. Newest-sample weights with every finest detail zeroed.
    for name in ["bior3.5", "rbio3.5", "db4"] {
        for tau in [4usize, 8] {
            println!("\n## newest-sample weights, {name}, tau = {tau} (oldest .. newest)");
            for mode in MODES {
                let w = newest_sample_weights(&Wavelet::new(name)?, mode, tau, 1)?;
                let s: Vec<String> = w.iter().map(|v| format!("{v:.4}")).collect();
                println!("{:13} [{}]  sum {:.4}", mode.name(), s.join(", "), w.iter().sum::<f64>());
            }
        }
    }

    // 3. White noise (σ = 1): std of x[k] − estimate[k], paper and causal modes, MAD universal threshold.
    println!("\n## white noise, bior3.5: std(x_k - estimate_k) / sigma over 20000 epochs");
    println!("mode | estimator | tau=4 | tau=8 | tau=16 | tau=32");
    for estimator_mode in [EstimatorMode::Paper, EstimatorMode::Causal] {
        for mode in MODES {
            let mut row = Vec::new();
            for tau in [4usize, 8, 16, 32] {
                let mut cfg = EstimatorConfig::paper(Wavelet::new("bior3.5")?, tau);
                cfg.mode = mode;
                cfg.estimator_mode = estimator_mode;
                let mut est = SlidingEstimator::new(cfg)?;
                let mut g = Gauss(0x5EED + tau as u64);
                let (mut s, mut s2, mut n) = (0.0, 0.0, 0.0);
                for _ in 0..20_000 {
                    let v = g.next();
                    if let Some(e) = est.push(v) {
                        let r = v - e;
                        s += r;
                        s2 += r * r;
                        n += 1.0;
                    }
                }
                row.push(format!("{:.3}", (s2 / n - (s / n).powi(2)).sqrt()));
            }
            println!("{} | {:?} | {}", mode.name(), estimator_mode, row.join(" | "));
        }
    }
    Ok(())
}
