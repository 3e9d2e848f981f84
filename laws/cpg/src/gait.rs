//! Legs, gaits and the desired phase-difference matrices ψ of seed 002 eq. (1).
//!
//! Leg order (index i of φ_i, the paper's order): 0 = FL (front left, LF), 1 = FR (front
//! right, RF), 2 = RL (rear left, LH), 3 = RR (rear right, RH).
//!
//! Every gait here is a *consistent* ψ: there are per-leg phase offsets θ_i with
//! ψ_ij = θ_j − θ_i, so the fixed point of eq. (1) is φ_j − φ_i = ψ_ij for all pairs. θ_i is
//! minus the touchdown lag of leg i behind FL, in rad (a leg whose phase is ahead by x touched
//! down x/(2π) cycles earlier); this is the paper's sign: ψ_trot,12 = −π.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Number of legs / oscillators.
pub const NUM_LEGS: usize = 4;

/// One leg; `as usize` is its index in every `[_; 4]` of this crate (the paper's order).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Leg {
    /// FL in the paper (LF), index 0.
    FrontLeft = 0,
    /// FR in the paper (RF), index 1.
    FrontRight = 1,
    /// RL in the paper (LH), index 2.
    RearLeft = 2,
    /// RR in the paper (RH), index 3.
    RearRight = 3,
}

impl Leg {
    /// All legs in index order.
    pub const ALL: [Leg; NUM_LEGS] = [Leg::FrontLeft, Leg::FrontRight, Leg::RearLeft, Leg::RearRight];

    /// Index into `[_; 4]` arrays.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The paper's label (FL, FR, RL, RR).
    pub fn paper_label(self) -> &'static str {
        match self {
            Leg::FrontLeft => "FL",
            Leg::FrontRight => "FR",
            Leg::RearLeft => "RL",
            Leg::RearRight => "RR",
        }
    }
}

/// A gait: which ψ matrix eq. (1) converges to. Pronk and trot are the paper's; bound, pace
/// and walk are Tendon's additions with the same convention.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Gait {
    /// All four legs in phase (paper: ψ_pronk = 0). θ = [0, 0, 0, 0].
    Pronk,
    /// Diagonal pairs FL+RR and FR+RL half a cycle apart (paper's ψ_trot). θ = [0, −π, −π, 0].
    Trot,
    /// Front pair in phase, rear pair half a cycle later. θ = [0, 0, −π, −π].
    Bound,
    /// Left pair in phase, right pair half a cycle later. θ = [0, −π, 0, −π].
    Pace,
    /// Lateral-sequence walk (touchdowns FL, RR, FR, RL a quarter cycle apart, i.e. each
    /// hind foot followed by the ipsilateral fore foot). θ = [0, −π, −3π/2, −π/2].
    /// A static walk needs duty factor ≥ 0.75 (set in `CpgParams`, not part of the gait).
    Walk,
}

impl Gait {
    /// All gaits.
    pub const ALL: [Gait; 5] = [Gait::Pronk, Gait::Trot, Gait::Bound, Gait::Pace, Gait::Walk];

    /// Per-leg phase offsets θ_i, rad, with ψ_ij = θ_j − θ_i.
    pub fn phase_offsets_rad(self) -> [f64; NUM_LEGS] {
        match self {
            Gait::Pronk => [0.0, 0.0, 0.0, 0.0],
            Gait::Trot => [0.0, -PI, -PI, 0.0],
            Gait::Bound => [0.0, 0.0, -PI, -PI],
            Gait::Pace => [0.0, -PI, 0.0, -PI],
            Gait::Walk => [0.0, -PI, -1.5 * PI, -0.5 * PI],
        }
    }

    /// ψ of eq. (1), rad: `psi[i][j]` is the desired φ_j − φ_i.
    pub fn psi_matrix_rad(self) -> [[f64; NUM_LEGS]; NUM_LEGS] {
        psi_from_offsets(&self.phase_offsets_rad())
    }
}

/// ψ_ij = θ_j − θ_i.
pub fn psi_from_offsets(theta_rad: &[f64; NUM_LEGS]) -> [[f64; NUM_LEGS]; NUM_LEGS] {
    let mut psi = [[0.0; NUM_LEGS]; NUM_LEGS];
    for (i, row) in psi.iter_mut().enumerate() {
        for (j, p) in row.iter_mut().enumerate() {
            *p = theta_rad[j] - theta_rad[i];
        }
    }
    psi
}

/// The command a CPG step follows: which gait's ψ to converge to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaitCommand {
    /// Target gait; a change moves the ψ targets through eq. (6) smoothing, never the phases.
    pub gait: Gait,
}

impl Default for GaitCommand {
    fn default() -> Self {
        Self { gait: Gait::Trot }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trot_psi_is_the_papers_matrix() {
        let paper = [[0.0, -PI, -PI, 0.0], [PI, 0.0, 0.0, PI], [PI, 0.0, 0.0, PI], [0.0, -PI, -PI, 0.0]];
        assert_eq!(Gait::Trot.psi_matrix_rad(), paper);
        assert_eq!(Gait::Pronk.psi_matrix_rad(), [[0.0; 4]; 4]);
    }

    #[test]
    fn psi_is_antisymmetric_and_consistent_for_every_gait() {
        for g in Gait::ALL {
            let p = g.psi_matrix_rad();
            for i in 0..4 {
                for j in 0..4 {
                    assert_eq!(p[i][j], -p[j][i], "{g:?} {i}{j}");
                    for k in 0..4 {
                        assert!((p[i][j] + p[j][k] - p[i][k]).abs() < 1e-12);
                    }
                }
            }
        }
    }
}
