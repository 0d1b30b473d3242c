//! The filter state: estimate x, covariance P and the ambiguity bookkeeping, as one `Clone` value.
//!
//! Layout of x (and of the rows/columns of P):
//!
//! | indices | content | unit |
//! |---|---|---|
//! | `0..3` | rover position, ECEF | m |
//! | `3..6` | rover velocity, ECEF (constant velocity / acceleration models) | m/s |
//! | `6..9` | rover acceleration, ECEF (constant acceleration model) | m/s² |
//! | `n_dyn..n` | single-difference (rover − base) carrier-phase ambiguities, one per satellite and frequency | cycles |
//!
//! Ambiguities are stored compactly in the order they were added; [`FilterState::ambiguity_index`] maps a
//! caller-chosen [`AmbiguityKey`] to its state index (removing one shifts the later ones down by one).
//! Ambiguities are in **cycles** of their own carrier: a design-matrix entry for a phase measurement in metres
//! is therefore ±λ (see [`crate::MeasurementModel::push_double_difference`]).
//!
//! The state is a plain value: `clone()` is a snapshot, `clone_from()` restores one without reallocating
//! (both buffers are sized once for the maximum dimension), and `==` compares bit for bit.

use faer::MatRef;

use crate::dense::Buf;
use crate::error::{check_finite, KalmanError, Result};

/// Opaque caller-chosen identity of one single-difference ambiguity (e.g. `satellite_index << 4 | signal`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct AmbiguityKey(pub u32);

/// Estimate, covariance and ambiguity bookkeeping of the filter.
#[derive(Debug, PartialEq)]
pub struct FilterState {
    pub(crate) n_dyn: usize,
    pub(crate) n: usize,
    pub(crate) x: Vec<f64>,
    pub(crate) p: Buf,
    pub(crate) keys: Vec<AmbiguityKey>,
    /// Number of updates applied since construction (bookkeeping only).
    pub(crate) updates: u64,
}

impl Clone for FilterState {
    fn clone(&self) -> Self {
        Self {
            n_dyn: self.n_dyn,
            n: self.n,
            x: self.x.clone(),
            p: self.p.clone(),
            keys: {
                let mut k = Vec::with_capacity(self.keys.capacity());
                k.extend_from_slice(&self.keys);
                k
            },
            updates: self.updates,
        }
    }

    /// Restores `self` from `source` reusing the existing buffers (no allocation when capacities match).
    ///
    /// Outside the leading `n × n` block P is zero, and x is zero beyond `n` (every operation that shrinks the
    /// state zeroes what it leaves). With equal capacities only the leading `m × m` block, `m` the larger of
    /// the two dimensions, can differ, so only it is copied: the result is bit for bit the whole-buffer copy,
    /// at a fraction of the cost (441 of 11 025 entries for 21 states in a 105-state buffer).
    fn clone_from(&mut self, source: &Self) {
        let m = self.n.max(source.n);
        if self.p.same_shape(&source.p) && self.x.len() == source.x.len() && m <= self.x.len() {
            self.x[..m].copy_from_slice(&source.x[..m]);
            self.p.copy_leading_from(&source.p, m);
        } else {
            self.x.clone_from(&source.x);
            self.p.clone_from(&source.p);
        }
        self.n_dyn = source.n_dyn;
        self.n = source.n;
        self.keys.clear();
        self.keys.extend_from_slice(&source.keys);
        self.updates = source.updates;
    }
}

impl FilterState {
    /// A state with `n_dyn` dynamic states (zero, with the given diagonal variances) and room for
    /// `max_ambiguities` ambiguities.
    pub(crate) fn new(n_dyn: usize, max_ambiguities: usize) -> Self {
        let n_max = n_dyn + max_ambiguities;
        Self {
            n_dyn,
            n: n_dyn,
            x: vec![0.0; n_max],
            p: Buf::new_padded(n_max, n_max),
            keys: Vec::with_capacity(max_ambiguities),
            updates: 0,
        }
    }

    /// Current state dimension n = dynamic states + active ambiguities.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Number of dynamic (rover) states: 3, 6 or 9.
    pub fn dynamics_dim(&self) -> usize {
        self.n_dyn
    }

    /// Maximum number of ambiguities this state can hold.
    pub fn max_ambiguities(&self) -> usize {
        self.keys.capacity()
    }

    /// Number of updates applied so far.
    pub fn update_count(&self) -> u64 {
        self.updates
    }

    /// The estimate x (length [`Self::dim`]).
    pub fn x(&self) -> &[f64] {
        &self.x[..self.n]
    }

    /// The covariance P (`dim × dim`).
    pub fn covariance(&self) -> MatRef<'_, f64> {
        self.p.view(self.n, self.n)
    }

    /// Rover position, ECEF metres.
    pub fn position_m(&self) -> [f64; 3] {
        [self.x[0], self.x[1], self.x[2]]
    }

    /// Covariance of the rover position (3 × 3, m²).
    pub fn position_covariance_m2(&self) -> [[f64; 3]; 3] {
        let mut c = [[0.0; 3]; 3];
        for (i, row) in c.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = self.p.get(i, j);
            }
        }
        c
    }

    /// Rover velocity, ECEF m/s (constant velocity and constant acceleration models only).
    pub fn velocity_mps(&self) -> Option<[f64; 3]> {
        (self.n_dyn >= 6).then(|| [self.x[3], self.x[4], self.x[5]])
    }

    /// Rover acceleration, ECEF m/s² (constant acceleration model only).
    pub fn acceleration_mps2(&self) -> Option<[f64; 3]> {
        (self.n_dyn >= 9).then(|| [self.x[6], self.x[7], self.x[8]])
    }

    /// Keys of the active ambiguities, in state order (state index = `dynamics_dim() + position`).
    pub fn ambiguity_keys(&self) -> &[AmbiguityKey] {
        &self.keys
    }

    /// State index of an ambiguity (column of H to use for it).
    pub fn ambiguity_index(&self, key: AmbiguityKey) -> Option<usize> {
        self.keys.iter().position(|k| *k == key).map(|i| self.n_dyn + i)
    }

    /// Estimate (cycles) and variance (cycles²) of an ambiguity.
    pub fn ambiguity_cycles(&self, key: AmbiguityKey) -> Option<(f64, f64)> {
        self.ambiguity_index(key).map(|i| (self.x[i], self.p.get(i, i)))
    }

    /// Whether an ambiguity is in the state.
    pub fn has_ambiguity(&self, key: AmbiguityKey) -> bool {
        self.keys.contains(&key)
    }

    /// Sets the rover position and its (isotropic) variance, clearing its correlations with everything else.
    pub fn set_position(&mut self, position_m: [f64; 3], variance_m2: f64) -> Result<()> {
        check_finite("position_m", &position_m)?;
        check_variance("position variance_m2", variance_m2)?;
        for (i, &p) in position_m.iter().enumerate() {
            self.x[i] = p;
            self.isolate(i, variance_m2);
        }
        Ok(())
    }

    /// Sets dynamic state `index` (0..dynamics_dim) to `value` with `variance`, clearing its correlations.
    pub fn set_dynamic_state(&mut self, index: usize, value: f64, variance: f64) -> Result<()> {
        if index >= self.n_dyn {
            return Err(KalmanError::DimensionMismatch {
                what: "dynamic state index (must be < dynamics_dim)",
                expected: self.n_dyn,
                got: index,
            });
        }
        check_finite("dynamic state value", &[value])?;
        check_variance("dynamic state variance", variance)?;
        self.x[index] = value;
        self.isolate(index, variance);
        Ok(())
    }

    /// Adds a new ambiguity state (cycles) with initial value and variance (cycles²), uncorrelated with the
    /// rest; returns its state index.
    pub fn add_ambiguity(&mut self, key: AmbiguityKey, value_cycles: f64, variance_cycles2: f64) -> Result<usize> {
        if self.has_ambiguity(key) {
            return Err(KalmanError::DuplicateAmbiguity(key));
        }
        if self.keys.len() == self.keys.capacity() {
            return Err(KalmanError::CapacityExceeded {
                what: "ambiguity states",
                capacity: self.keys.capacity(),
                requested: self.keys.len() + 1,
            });
        }
        check_finite("ambiguity value_cycles", &[value_cycles])?;
        check_variance("ambiguity variance_cycles2", variance_cycles2)?;
        let i = self.n;
        self.keys.push(key);
        self.n += 1;
        self.x[i] = value_cycles;
        self.isolate(i, variance_cycles2);
        Ok(i)
    }

    /// Replaces the estimate and its covariance (current dimension n = [`Self::dim`]): x of length n, P of
    /// n × n, whose lower triangle is read and mirrored (P stays exactly symmetric). Positive definiteness is
    /// the caller's to guarantee (an update on an indefinite P fails with
    /// [`KalmanError::NotPositiveDefinite`]). For restoring a saved estimate or setting up a problem.
    pub fn set_estimate(&mut self, x: &[f64], p: MatRef<'_, f64>) -> Result<()> {
        let n = self.n;
        if x.len() != n {
            return Err(KalmanError::DimensionMismatch { what: "set_estimate x length", expected: n, got: x.len() });
        }
        if p.nrows() != n || p.ncols() != n {
            return Err(KalmanError::DimensionMismatch {
                what: "set_estimate P size",
                expected: n,
                got: if p.nrows() != n { p.nrows() } else { p.ncols() },
            });
        }
        check_finite("set_estimate x", x)?;
        for j in 0..n {
            for i in j..n {
                if !p[(i, j)].is_finite() {
                    return Err(KalmanError::NonFinite { what: "set_estimate P", index: i * n + j });
                }
            }
        }
        self.x[..n].copy_from_slice(x);
        for j in 0..n {
            for i in j..n {
                let v = p[(i, j)];
                self.p.set(i, j, v);
                self.p.set(j, i, v);
            }
        }
        Ok(())
    }

    /// Re-initialises an ambiguity (after a cycle slip): new value and variance, correlations cleared.
    pub fn reset_ambiguity(&mut self, key: AmbiguityKey, value_cycles: f64, variance_cycles2: f64) -> Result<()> {
        let i = self.ambiguity_index(key).ok_or(KalmanError::UnknownAmbiguity(key))?;
        check_finite("ambiguity value_cycles", &[value_cycles])?;
        check_variance("ambiguity variance_cycles2", variance_cycles2)?;
        self.x[i] = value_cycles;
        self.isolate(i, variance_cycles2);
        Ok(())
    }

    /// Removes an ambiguity (satellite lost); the later ambiguities move down one index.
    pub fn remove_ambiguity(&mut self, key: AmbiguityKey) -> Result<()> {
        let i = self.ambiguity_index(key).ok_or(KalmanError::UnknownAmbiguity(key))?;
        let n = self.n;
        self.keys.remove(i - self.n_dyn);
        self.x.copy_within(i + 1..n, i);
        self.x[n - 1] = 0.0;
        // Remove column i, then row i, of the n × n block.
        for j in i..n - 1 {
            for r in 0..n {
                let v = self.p.get(r, j + 1);
                self.p.set(r, j, v);
            }
        }
        for j in 0..n - 1 {
            for r in i..n - 1 {
                let v = self.p.get(r + 1, j);
                self.p.set(r, j, v);
            }
        }
        for r in 0..n {
            self.p.set(r, n - 1, 0.0);
            self.p.set(n - 1, r, 0.0);
        }
        self.n -= 1;
        Ok(())
    }

    /// Removes every ambiguity.
    pub fn clear_ambiguities(&mut self) {
        let n = self.n;
        for j in 0..n {
            for i in 0..n {
                if i >= self.n_dyn || j >= self.n_dyn {
                    self.p.set(i, j, 0.0);
                }
            }
        }
        self.x[self.n_dyn..n].fill(0.0);
        self.keys.clear();
        self.n = self.n_dyn;
    }

    /// Zeroes row and column `i` of P and puts `variance` on its diagonal.
    pub(crate) fn isolate(&mut self, i: usize, variance: f64) {
        for k in 0..self.n {
            self.p.set(i, k, 0.0);
            self.p.set(k, i, 0.0);
        }
        self.p.set(i, i, variance);
    }
}

fn check_variance(what: &'static str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(KalmanError::InvalidParameter { what, value: v, reason: "must be finite and > 0" })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The partial copy of `clone_from` gives exactly the whole-buffer copy (`==` compares every entry of the
    /// buffers), in both directions of a dimension change.
    #[test]
    fn clone_from_equals_a_full_copy() {
        let mut big = FilterState::new(3, 12);
        for i in 0..3 {
            big.isolate(i, 1.0 + i as f64);
        }
        for k in 0..8u32 {
            big.add_ambiguity(AmbiguityKey(k), k as f64 * 0.5, 4.0 + k as f64).unwrap();
        }
        // Correlations everywhere in the block.
        let n = big.n;
        for j in 0..n {
            for i in 0..n {
                if i != j {
                    big.p.set(i, j, 0.01 * (i + j) as f64);
                }
            }
        }
        let mut small = big.clone();
        small.remove_ambiguity(AmbiguityKey(3)).unwrap();
        small.remove_ambiguity(AmbiguityKey(7)).unwrap();
        small.add_ambiguity(AmbiguityKey(20), 1.5, 9.0).unwrap();
        small.remove_ambiguity(AmbiguityKey(0)).unwrap();

        let mut dst = big.clone();
        dst.clone_from(&small); // shrinking
        assert_eq!(dst, small.clone());
        dst.clone_from(&big); // growing
        assert_eq!(dst, big.clone());
        let mut cleared = big.clone();
        cleared.clear_ambiguities();
        dst.clone_from(&cleared);
        assert_eq!(dst, cleared.clone());
    }
}
