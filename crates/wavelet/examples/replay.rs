//! Replays recorded estimator inputs ("id value" per line, NaN = reset; e.g. the UPC L1+L2 WAV run's series)
//! (default configuration) and prints the number of estimates and a hash of their bits.
use rtkwave_wavelet::{
    EstimatorConfig, NoiseSigma, SlidingEstimator, ThresholdKind, ThresholdRule, ThresholdScope, Wavelet,
};
use std::collections::HashMap;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let text = std::fs::read_to_string(&args[1]).unwrap();
    let reps: usize = args.get(2).map_or(1, |a| a.parse().unwrap());
    let exact = args.get(3).is_some_and(|a| a == "exact");
    let mut cfg = EstimatorConfig::paper(Wavelet::new("rbio3.5").unwrap(), 64);
    cfg.levels = 4;
    cfg.rule =
        ThresholdRule { kind: ThresholdKind::Soft, sigma: NoiseSigma::Mad, scope: ThresholdScope::LevelDependent };
    let items: Vec<(usize, f64)> = text
        .lines()
        .map(|l| {
            let mut it = l.split(' ');
            (it.next().unwrap().parse().unwrap(), it.next().unwrap().parse().unwrap())
        })
        .collect();
    let mut ids: HashMap<usize, usize> = HashMap::new();
    let items: Vec<(usize, f64)> = items
        .into_iter()
        .map(|(id, v)| {
            let n = ids.len();
            (*ids.entry(id).or_insert(n), v)
        })
        .collect();
    let mut hash = 0u64;
    let mut count = 0usize;
    for _ in 0..reps {
        let mut ests: Vec<SlidingEstimator> = (0..ids.len())
            .map(|_| {
                if exact {
                    SlidingEstimator::new_exact(cfg.clone()).unwrap()
                } else {
                    SlidingEstimator::new(cfg.clone()).unwrap()
                }
            })
            .collect();
        for &(i, v) in &items {
            let e = &mut ests[i];
            if v.is_nan() {
                e.reset();
                continue;
            }
            if let Some(x) = e.push(std::hint::black_box(v)) {
                hash = hash.rotate_left(5) ^ x.to_bits();
                count += 1;
            }
        }
    }
    println!("{count} estimates, hash {hash:016x}");
}
