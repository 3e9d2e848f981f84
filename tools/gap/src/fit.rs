//! Bounded Levenberg–Marquardt on a residual vector, from a few starts, with 95 % confidence
//! intervals from the Jacobian at the optimum: Cov = s² (JᵀJ)⁻¹, s² = SSE/(n − k).
//!
//! Parameters are optimised in box-normalised coordinates z ∈ [0, 1] (linear in p, or in 1/p
//! for stiffnesses, where the response is closer to linear); steps are projected onto the box.

use nalgebra::{DMatrix, DVector};

/// One fitted parameter: name, bounds and scaling.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamDef {
    /// Vocabulary parameter name.
    pub name: &'static str,
    /// Lower bound (physical units).
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Optimise 1/p linearly (lo > 0 required).
    pub inverse: bool,
}

impl ParamDef {
    /// Linear parameter.
    pub fn lin(name: &'static str, lo: f64, hi: f64) -> Self {
        ParamDef { name, lo, hi, inverse: false }
    }
    /// Parameter optimised as 1/p.
    pub fn inv(name: &'static str, lo: f64, hi: f64) -> Self {
        ParamDef { name, lo, hi, inverse: true }
    }
    fn to_p(&self, z: f64) -> f64 {
        let z = z.clamp(0.0, 1.0);
        if self.inverse {
            1.0 / (1.0 / self.hi + z * (1.0 / self.lo - 1.0 / self.hi))
        } else {
            self.lo + z * (self.hi - self.lo)
        }
    }
    fn to_z(&self, p: f64) -> f64 {
        let z =
            if self.inverse { (1.0 / p - 1.0 / self.hi) / (1.0 / self.lo - 1.0 / self.hi) } else { (p - self.lo) / (self.hi - self.lo) };
        if z.is_finite() {
            z.clamp(0.0, 1.0)
        } else {
            0.5
        }
    }
    /// dp/dz at z.
    fn dp_dz(&self, z: f64) -> f64 {
        let h = 1e-6;
        (self.to_p((z + h).min(1.0)) - self.to_p((z - h).max(0.0))) / ((z + h).min(1.0) - (z - h).max(0.0))
    }
}

/// Result of a fit.
#[derive(Debug, Clone, PartialEq)]
pub struct FitResult {
    /// Fitted parameters (physical units).
    pub params: Vec<f64>,
    /// SSE of the residual at the optimum.
    pub cost: f64,
    /// Residual count.
    pub n: usize,
    /// 95 % intervals, one per parameter (NaN bounds when not identifiable).
    pub ci95: Vec<[f64; 2]>,
    /// Residual evaluations used.
    pub evaluations: usize,
}

fn sq(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum()
}

/// Fit `residual(p)` (None = the model refused these parameters) over `defs`, starting from the
/// best of `starts` (physical values). `max_iter` LM iterations.
pub fn fit(residual: &dyn Fn(&[f64]) -> Option<Vec<f64>>, defs: &[ParamDef], starts: &[Vec<f64>], max_iter: usize) -> Option<FitResult> {
    let k = defs.len();
    let to_p = |z: &[f64]| -> Vec<f64> { defs.iter().zip(z).map(|(d, z)| d.to_p(*z)).collect() };
    let mut evals = 0usize;
    let mut eval = |z: &[f64]| -> Option<Vec<f64>> {
        evals += 1;
        residual(&to_p(z)).filter(|r| r.iter().all(|v| v.is_finite()))
    };
    // Best start.
    let mut best: Option<(Vec<f64>, Vec<f64>, f64)> = None;
    for s in starts {
        let z: Vec<f64> = defs.iter().zip(s).map(|(d, p)| d.to_z(*p)).collect();
        if let Some(r) = eval(&z) {
            let c = sq(&r);
            if best.as_ref().is_none_or(|b| c < b.2) {
                best = Some((z, r, c));
            }
        }
    }
    let (mut z, mut r, mut cost) = best?;
    let mut lambda = 1e-2;
    let mut jac: Option<DMatrix<f64>> = None;
    for _ in 0..max_iter {
        // Forward-difference Jacobian in z.
        let n = r.len();
        let mut j = DMatrix::<f64>::zeros(n, k);
        let mut ok = true;
        for c in 0..k {
            let step = if z[c] + 1e-3 <= 1.0 { 1e-3 } else { -1e-3 };
            let mut zc = z.clone();
            zc[c] += step;
            match eval(&zc) {
                Some(rc) if rc.len() == n => {
                    for i in 0..n {
                        j[(i, c)] = (rc[i] - r[i]) / step;
                    }
                }
                _ => ok = false,
            }
        }
        if !ok {
            break;
        }
        let jt = j.transpose();
        let jtj = &jt * &j;
        let g = &jt * DVector::from_column_slice(&r);
        jac = Some(j);
        let mut improved = false;
        for _ in 0..6 {
            let mut a = jtj.clone();
            for d in 0..k {
                a[(d, d)] += lambda * (jtj[(d, d)].max(1e-12));
            }
            let Some(delta) = a.lu().solve(&(-&g)) else {
                lambda *= 10.0;
                continue;
            };
            let zn: Vec<f64> = (0..k).map(|d| (z[d] + delta[d]).clamp(0.0, 1.0)).collect();
            if let Some(rn) = eval(&zn) {
                let cn = sq(&rn);
                if cn < cost {
                    let rel = (cost - cn) / cost.max(1e-300);
                    let moved: f64 = (0..k).map(|d| (zn[d] - z[d]).abs()).fold(0.0, f64::max);
                    z = zn;
                    r = rn;
                    cost = cn;
                    lambda = (lambda / 3.0).max(1e-7);
                    improved = rel > 1e-7 && moved > 1e-7;
                    break;
                }
            }
            lambda *= 4.0;
        }
        if !improved {
            break;
        }
    }
    let params = to_p(&z);
    let n = r.len();
    let ci95 = match jac {
        Some(jz) if n > k => {
            let mut jp = jz;
            for c in 0..k {
                let s = defs[c].dp_dz(z[c]);
                for i in 0..n {
                    jp[(i, c)] /= s;
                }
            }
            let s2 = cost / (n - k) as f64;
            let info = jp.transpose() * &jp;
            match info.try_inverse() {
                Some(cov) => (0..k)
                    .map(|c| {
                        let sd = (s2 * cov[(c, c)]).max(0.0).sqrt();
                        [params[c] - 1.96 * sd, params[c] + 1.96 * sd]
                    })
                    .collect(),
                None => vec![[f64::NAN, f64::NAN]; k],
            }
        }
        _ => vec![[f64::NAN, f64::NAN]; k],
    };
    Some(FitResult { params, cost, n, ci95, evaluations: evals })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_an_exponential_within_bounds() {
        let t: Vec<f64> = (0..200).map(|k| k as f64 * 0.01).collect();
        let y: Vec<f64> = t.iter().map(|t| 3.0 * (-1.7 * t).exp()).collect();
        let res = |p: &[f64]| -> Option<Vec<f64>> { Some(t.iter().zip(&y).map(|(t, y)| p[0] * (-p[1] * t).exp() - y).collect()) };
        let defs = [ParamDef::lin("a", 0.0, 10.0), ParamDef::inv("b", 0.1, 10.0)];
        let f = fit(&res, &defs, &[vec![1.0, 1.0], vec![5.0, 5.0]], 40).unwrap_or_else(|| panic!("no fit"));
        assert!((f.params[0] - 3.0).abs() < 1e-4 && (f.params[1] - 1.7).abs() < 1e-4, "{f:?}");
    }
}
