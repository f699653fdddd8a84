//! The rapier backend's own settings (`[scene.rapier]` in a training config).

use serde::{Deserialize, Serialize};

/// Rapier's solver and contact settings, and how the fingers are carried (defaults chosen on the
/// grasp scene; see ARCHITECTURE.md "Simulation").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RapierConfig {
    /// Solver iterations (substeps) per step (default: 1; docs/design.md §3: one substep is the
    /// main speed lever and kept grasps stable).
    pub solver_iterations: usize,
    /// PGS iterations inside each solver iteration (default: 4).
    pub pgs_iterations: usize,
    /// Stabilisation (position-correction) iterations per solver iteration (default: 1).
    pub stabilization_iterations: usize,
    /// Contact spring natural frequency (Hz) (default: 400; docs/design.md §3: rapier's default
    /// 30 Hz lets a ball sink 6.6 mm into the fingers).
    pub contact_natural_frequency: f32,
    /// Contact spring damping ratio (default: 1.0).
    pub contact_damping_ratio: f32,
    /// Length unit hint for the solver's tolerances (m) (default: 0.1: the hand's scale).
    pub length_unit: f32,
    /// Fraction of the base's effective inertia given to each invisible *driver* body that
    /// carries a branch (a finger) (default: `None` = 1 / number of branches). The drivers and
    /// the base proxy together stand for the arm at the base: a contact stopping one of them is
    /// resisted with a realistic inertia, so its impulse fed back to the arm is realistic. (The
    /// 100 kg drivers of docs/design.md §3 track the palm exactly but turn any stiff finger contact,
    /// e.g. a fingertip on the table, into a 100 kg impulse on a 5 kg arm.)
    pub driver_share: Option<f32>,
    /// Treat the fingers' Coriolis and gyroscopic forces explicitly, as MuJoCo's `Euler` and
    /// `implicitfast` integrators do (default: true): each finger multibody then assembles and
    /// factorises one mass matrix per step instead of two (rapier's semi-implicit Coriolis
    /// matrix; vendor/rapier3d/PATCHES.md). The fingers' angular velocities (a few rad/s) are
    /// far below `1/dt`; `false` restores rapier's default.
    pub explicit_coriolis: bool,
    /// Continuous-collision-detection substeps for fast bodies (rapier's `max_ccd_substeps`)
    /// (default: 1, rapier's). 0 turns it off, as MuJoCo has none: rapier's fast-body test on
    /// every body after every step is then saved (2.4 % of a grasp-scene step, measured
    /// 2026-12-24). It does fire in the grasp scene for the thin watch (its scripted success
    /// over 600 placements: 91.2 % off, 92.7 % on; the other objects' shake figures over 8 trials
    /// each were bit for bit the same).
    pub ccd_substeps: usize,
}

impl Default for RapierConfig {
    fn default() -> Self {
        Self {
            solver_iterations: 1,
            pgs_iterations: 4,
            stabilization_iterations: 1,
            contact_natural_frequency: 400.0,
            contact_damping_ratio: 1.0,
            length_unit: 0.1,
            driver_share: None,
            explicit_coriolis: true,
            ccd_substeps: 1,
        }
    }
}
