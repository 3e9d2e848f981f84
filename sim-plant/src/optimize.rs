//! Differential evolution (Storn & Price, DE/rand/1/bin), the minimiser seed 002 §V-D used
//! (through SciPy) to fit the unknown leg damping. Box-bounded, seeded, deterministic.
//!
//! Per generation, for each member x_i: pick distinct r1, r2, r3 ≠ i, mutant
//! v = x_r1 + F (x_r2 − x_r3) (reflected into the bounds), binomial crossover with rate CR
//! (one coordinate always from v), keep the trial if f(trial) ≤ f(x_i). Stops after
//! `max_generations` or when the population's cost spread is below `tolerance`.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// DE settings. Defaults follow SciPy's `differential_evolution` (F = 0.5–1 dithered there;
/// here fixed 0.7), CR = 0.7.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeParams {
    /// Population size (≥ 4).
    pub population: usize,
    /// Differential weight F, (0, 2].
    pub differential_weight: f64,
    /// Crossover rate CR, [0, 1].
    pub crossover_rate: f64,
    /// Generation budget (≥ 1).
    pub max_generations: usize,
    /// Stop when max cost − min cost of the population ≤ this, ≥ 0.
    pub tolerance: f64,
    /// RNG seed.
    pub seed: u64,
}

impl Default for DeParams {
    fn default() -> Self {
        Self { population: 15, differential_weight: 0.7, crossover_rate: 0.7, max_generations: 100, tolerance: 1e-9, seed: 1 }
    }
}

/// Why [`minimize`] refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DeError {
    /// Empty bounds or a lower bound not below its upper bound (or not finite).
    #[error("bound {index} = [{lower}, {upper}] is not a finite interval with lower < upper")]
    BadBounds { index: usize, lower: f64, upper: f64 },
    /// No dimensions.
    #[error("no parameters to optimise")]
    NoDimensions,
    /// Settings out of range.
    #[error("DE setting {name} = {value} is out of range")]
    BadSetting { name: &'static str, value: f64 },
}

/// Result of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DeResult {
    /// Best point found.
    pub best: Vec<f64>,
    /// Its cost.
    pub best_cost: f64,
    /// Generations run.
    pub generations: usize,
    /// Cost evaluations made.
    pub evaluations: usize,
    /// Best cost after each generation (index 0 = initial population).
    pub history: Vec<f64>,
}

/// Minimises `cost` over the box `bounds` ([lower, upper] per dimension). A non-finite cost
/// counts as +∞.
pub fn minimize<F>(mut cost: F, bounds: &[(f64, f64)], params: &DeParams) -> Result<DeResult, DeError>
where
    F: FnMut(&[f64]) -> f64,
{
    if bounds.is_empty() {
        return Err(DeError::NoDimensions);
    }
    for (index, &(lower, upper)) in bounds.iter().enumerate() {
        if !(lower.is_finite() && upper.is_finite() && lower < upper) {
            return Err(DeError::BadBounds { index, lower, upper });
        }
    }
    if params.population < 4 {
        return Err(DeError::BadSetting { name: "population", value: params.population as f64 });
    }
    if !(params.differential_weight > 0.0 && params.differential_weight <= 2.0) {
        return Err(DeError::BadSetting { name: "differential_weight", value: params.differential_weight });
    }
    if !(0.0..=1.0).contains(&params.crossover_rate) {
        return Err(DeError::BadSetting { name: "crossover_rate", value: params.crossover_rate });
    }
    if params.max_generations == 0 {
        return Err(DeError::BadSetting { name: "max_generations", value: 0.0 });
    }
    if params.tolerance.is_nan() || params.tolerance < 0.0 {
        return Err(DeError::BadSetting { name: "tolerance", value: params.tolerance });
    }
    let dim = bounds.len();
    let np = params.population;
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let mut eval = |x: &[f64]| {
        let c = cost(x);
        if c.is_finite() {
            c
        } else {
            f64::INFINITY
        }
    };

    // Latin-hypercube-like start: stratified per dimension, shuffled.
    let mut pop: Vec<Vec<f64>> = vec![vec![0.0; dim]; np];
    for (d, &(lo, hi)) in bounds.iter().enumerate() {
        let mut strata: Vec<usize> = (0..np).collect();
        for k in (1..np).rev() {
            let j = rng.gen_range(0..=k);
            strata.swap(k, j);
        }
        for (m, member) in pop.iter_mut().enumerate() {
            let u = (strata[m] as f64 + rng.gen::<f64>()) / np as f64;
            member[d] = lo + u * (hi - lo);
        }
    }
    let mut costs: Vec<f64> = pop.iter().map(|x| eval(x)).collect();
    let mut evaluations = np;
    let best_of = |costs: &[f64]| {
        let mut b = 0;
        for (i, &c) in costs.iter().enumerate() {
            if c < costs[b] {
                b = i;
            }
        }
        b
    };
    let mut history = vec![costs[best_of(&costs)]];
    let mut generations = 0;
    let mut trial = vec![0.0; dim];
    while generations < params.max_generations {
        let spread = costs.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - costs.iter().cloned().fold(f64::INFINITY, f64::min);
        if spread.is_finite() && spread <= params.tolerance {
            break;
        }
        generations += 1;
        for i in 0..np {
            let pick = |rng: &mut ChaCha8Rng, not: &[usize]| loop {
                let r = rng.gen_range(0..np);
                if !not.contains(&r) {
                    break r;
                }
            };
            let r1 = pick(&mut rng, &[i]);
            let r2 = pick(&mut rng, &[i, r1]);
            let r3 = pick(&mut rng, &[i, r1, r2]);
            let forced = rng.gen_range(0..dim);
            for d in 0..dim {
                let (lo, hi) = bounds[d];
                trial[d] = if d == forced || rng.gen::<f64>() < params.crossover_rate {
                    let v = pop[r1][d] + params.differential_weight * (pop[r2][d] - pop[r3][d]);
                    reflect(v, lo, hi)
                } else {
                    pop[i][d]
                };
            }
            let c = eval(&trial);
            evaluations += 1;
            if c <= costs[i] {
                pop[i].copy_from_slice(&trial);
                costs[i] = c;
            }
        }
        history.push(costs[best_of(&costs)]);
    }
    let b = best_of(&costs);
    Ok(DeResult { best: pop[b].clone(), best_cost: costs[b], generations, evaluations, history })
}

/// Reflects `v` into [lo, hi] (then clamps, for mutants far outside).
fn reflect(v: f64, lo: f64, hi: f64) -> f64 {
    let r = if v < lo {
        lo + (lo - v)
    } else if v > hi {
        hi - (v - hi)
    } else {
        v
    };
    r.clamp(lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_rosenbrock_minimum_and_is_deterministic() {
        let rosen = |x: &[f64]| 100.0 * (x[1] - x[0] * x[0]).powi(2) + (1.0 - x[0]).powi(2);
        let p = DeParams { population: 20, max_generations: 300, ..DeParams::default() };
        let bounds = [(-2.0, 2.0), (-1.0, 3.0)];
        let Ok(a) = minimize(rosen, &bounds, &p) else { panic!("valid setup refused") };
        let Ok(b) = minimize(rosen, &bounds, &p) else { panic!("valid setup refused") };
        assert_eq!(a, b);
        assert!((a.best[0] - 1.0).abs() < 1e-3 && (a.best[1] - 1.0).abs() < 2e-3, "{:?}", a.best);
        // Best cost never increases (greedy selection).
        assert!(a.history.windows(2).all(|w| w[1] <= w[0]));
    }

    #[test]
    fn refuses_bad_setups_and_survives_nan_costs() {
        assert_eq!(minimize(|_| 0.0, &[], &DeParams::default()), Err(DeError::NoDimensions));
        assert!(matches!(minimize(|_| 0.0, &[(1.0, 1.0)], &DeParams::default()), Err(DeError::BadBounds { index: 0, .. })));
        let r = minimize(|x| if x[0] < 0.5 { f64::NAN } else { (x[0] - 0.7).powi(2) }, &[(0.0, 1.0)], &DeParams::default());
        assert!(matches!(r, Ok(ref res) if (res.best[0] - 0.7).abs() < 1e-3));
    }
}
