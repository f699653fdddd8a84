//! Reference-grasp synthesis: one static grasp per object (palm pose in the object frame, the 24
//! hand joint angles, the five fingertip targets), found by search against the object's
//! geometry — any object, meshes included — without physics.
//!
//! Method (documented in ARCHITECTURE.md, "Reference grasps"):
//! 1. Candidate palm poses: palm down (the paper's approach is a vertical descent onto a
//!    pre-grasp 5 cm above the grasp), fingers pointing at a yaw ψ, offset (x, y) from the
//!    object's centre of mass; the palm is lowered until the open hand is `gap` from the object
//!    (or the table), within the heights the arm can reach and still lift by the scripted
//!    executor's lift ([`crate::grasp::scripted::DEFAULT_LIFT_M`]).
//! 2. Each finger closes along a synergy (proportional flexion of its joints; thumb: one of a
//!    few opposition postures, or one from a sampled map of its workspace that reaches the
//!    surface opposite the fingers — straight from open, or through a via posture where the
//!    straight line would run into the object) until one of its links touches the object or
//!    the table.
//! 3. The touching links give contacts (points, inward normals); the grasp's quality is the
//!    Ferrari–Canny ε of their soft-finger friction cones ([`crate::grasp::quality`]).
//! 4. The best candidate of the grid is refined by a seeded local random search.

use super::geometry::{
    hand_primitives, primitive_distance, probe_points, HandPrimitive, ObjectField,
};
use super::reference::{ReferenceContact, ReferenceGrasp, ReferenceQuality};
use crate::grasp::quality::{GraspQuality as Metric, GraspQualityConfig, TorqueScale};
use crate::grasp::scripted::DEFAULT_LIFT_M;
use crate::task::hand::{HandLayout, Part};
use crate::Result;
use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use vt_sim::{LinkId, ObjectSpec, RobotModel};

mod reach;
mod thumb;

use reach::*;
use thumb::*;

/// The best grasp of [`synthesize_candidates`].
pub fn synthesize(
    model: &RobotModel,
    hand: &HandLayout,
    object: &ObjectSpec,
    scene: &crate::SceneConfig,
    cfg: &SynthConfig,
) -> Result<ReferenceGrasp> {
    let mut all = synthesize_candidates(
        model,
        hand,
        object,
        scene,
        &SynthConfig {
            candidates: 1,
            ..cfg.clone()
        },
    )?;
    Ok(all.remove(0))
}

/// Configuration of [`synthesize`] (defaults in brackets, chosen on the paper's 8 objects).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SynthConfig {
    /// Palm yaws tried, evenly over `yaw_center_deg ± yaw_half_range_deg` [5].
    pub yaw_steps: usize,
    /// Yaw of the fingers' direction in the object frame around which to search (deg) [90:
    /// the arm's natural pointing direction, world +y, for an object at zero yaw].
    pub yaw_center_deg: f64,
    /// Half-width of the yaw search (deg) [15]: a yaw of the palm comes mostly from the arm's
    /// ARRy, which swings the palm sideways about the forearm origin 43 cm behind it; with the
    /// object's ±15° placement noise, ±30° is what ARTx (±25 cm) can still follow.
    pub yaw_half_range_deg: f64,
    /// Half-width of the (x, y) grid of offsets of the hand's grasp point (4 cm below the palm
    /// centre) from the object's centre of mass (m) [0.06: elongated objects are held off-centre].
    pub xy_half_range: f64,
    /// Grid step (m) [0.015].
    pub xy_step: f64,
    /// Palm–object gaps tried (m) [0, 0.01, 0.02, 0.035, 0.05]: 0 is a power grasp with palm
    /// contact; larger gaps let the fingers wrap low, slender objects from above.
    pub palm_gaps: Vec<f64>,
    /// Tilts of the fingers below the horizontal tried (deg) [0, 20, 35]: a tilted hand reaches
    /// lower with its fingertips (flat objects). Negative: fingers tilted up, the palm facing
    /// forward (refinement then goes down to 6° below the lowest, at most −46°, the arm's ARRx).
    pub pitches_deg: Vec<f64>,
    /// The quality metric recorded in the file [`GraspQualityConfig::default`: μ 0.5, soft
    /// finger, 8-edge cones].
    pub quality: GraspQualityConfig,
    /// Weight of the lift capacity ([`crate::grasp::quality::QualityReport::lift`]) next to ε in the
    /// score of a force-closure grasp [5; 0: ε alone]. ε weighs every wrench direction alike;
    /// a heavy object held off its centre of mass needs the lift direction: with 0, the
    /// water bottle's best grasps need 31 N (with thumb vias) or 62 N (without) of grip and
    /// none of 60 candidates is held; with 5, the shipped grasp needs 15 N and holds in 50 of
    /// 50 trials.
    pub lift_weight: f64,
    /// Cone edges used while searching [4]: ~3× faster hulls; the chosen grasp is re-scored
    /// with `quality`.
    pub search_cone_edges: usize,
    /// Iterations of local refinement from each refined seed [60].
    pub refine_iterations: usize,
    /// How many of the grid's best candidates are refined [4].
    pub refine_seeds: usize,
    /// How many distinct candidates [`synthesize_candidates`] returns [60].
    pub candidates: usize,
    /// Seed of the refinement [0].
    pub seed: u64,
    /// Via postures tried for the thumb [100; 0: straight paths only]. The thumb closes along
    /// a straight line in joint space from open; over a large object that line can run into it
    /// before the tip gets to the side opposite the fingers (the lying water bottle: the thumb
    /// lies along its axis, over it). With `thumb_via_samples` > 0, a target the straight path
    /// misses is tried again through each of that many seeded via postures: open → via clear
    /// of the object and the table, then via → target to first contact. The grasp file
    /// records the via ([`ReferenceGrasp::via`]) and the scripted executor closes through it.
    /// (100: 6 of the 8 shipped grasps close their thumb through a via.)
    pub thumb_via_samples: usize,
}

impl Default for SynthConfig {
    fn default() -> Self {
        Self {
            yaw_steps: 5,
            yaw_center_deg: 90.0,
            yaw_half_range_deg: 15.0,
            xy_half_range: 0.06,
            xy_step: 0.015,
            palm_gaps: vec![0.0, 0.01, 0.02, 0.035, 0.05],
            pitches_deg: vec![0.0, 20.0, 35.0],
            quality: GraspQualityConfig::default(),
            search_cone_edges: 4,
            lift_weight: 5.0,
            refine_iterations: 60,
            refine_seeds: 4,
            candidates: 60,
            seed: 0,
            thumb_via_samples: 100,
        }
    }
}

/// A candidate's free parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Params {
    x: f64,
    y: f64,
    yaw: f64,
    /// Tilt of the fingers below the horizontal (rad).
    pitch: f64,
    gap: f64,
    /// Abduction spread of the fingers (J3, rad; index +, ring/little −).
    spread: f64,
}

/// Closure synergies of the four fingers: the (J2, J1, J0) flexion reached at closure 1 (rad).
/// Wrap curls all joints (power grasp), pinch flexes the knuckle with straighter distal joints
/// (fingertips reach under the palm: flat objects), hook curls the distal joints.
const FINGER_SYNERGIES: [[f64; 3]; 3] = [[1.5, 1.5, 1.5], [1.5, 0.7, 0.35], [0.7, 1.5, 1.5]];

/// An evaluated candidate.
#[derive(Debug, Clone)]
struct Candidate {
    params: Params,
    /// Chosen finger synergy and thumb posture.
    synergy: usize,
    thumb: usize,
    /// The thumb's via posture, if it closes through one.
    thumb_via: Option<[f64; 5]>,
    /// Palm pose in the object frame.
    palm: Isometry3<f64>,
    /// Joint positions (one per model DoF; arm and wrist zero).
    q: Vec<f64>,
    contacts: Vec<ReferenceContact>,
    score: f64,
}

struct Ctx<'a> {
    model: &'a RobotModel,
    hand: &'a HandLayout,
    field: ObjectField<'a>,
    com: Point3<f64>,
    table_z: f64,
    cfg: &'a SynthConfig,
    /// Probe points of each collision primitive of each link (by link index order of
    /// `hand_primitives`).
    prims: Vec<HandPrimitive>,
    probes: Vec<(Vec<Point3<f64>>, f64)>,
    /// The grasp point in the palm frame.
    grasp_point: Vector3<f64>,
    /// The object's nominal pose in the world (scene placement, zero yaw).
    object_world: Isometry3<f64>,
    /// Arm and wrist joints (moved by IK).
    carrier: Vec<vt_sim::JointId>,
    /// The scene's start posture.
    q_start: Vec<f64>,
    /// The object's highest z in its frame.
    top: f64,
    /// The search metric and the torque scale.
    metric: Metric,
    tscale: TorqueScale,
    /// The thumb posture that `set_closure` closes to for variant `THUMB_POSTURES.len()`: the
    /// opposing posture from the workspace map being tried ([`Ctx::opposing_thumbs`]).
    thumb_ik: [f64; 5],
    /// Where `set_closure` starts the thumb (closure 0): open, or the via posture being tried.
    thumb_from: [f64; 5],
    /// Seeded via postures of the thumb ([`SynthConfig::thumb_via_samples`]).
    thumb_vias: Vec<[f64; 5]>,
    /// Sampled thumb postures, and the index of one whose tip lies in each 6 mm voxel of
    /// the palm frame (the thumb's workspace, [`voxel`]).
    thumb_samples: Vec<[f64; 5]>,
    thumb_workspace: VoxelMap,
    /// Surface points of the object with inward normals (object frame).
    surface: Vec<(Point3<f64>, Vector3<f64>)>,
    /// The scene's placement noise (m, rad): a kept grasp must be reachable at its extremes.
    placement_noise: (f64, f64),
    /// Cached reach bounds per rounded (yaw, pitch, x, y).
    reach_cache: std::collections::HashMap<ReachKey, Option<(f64, f64)>>,
}

/// A palm placement rounded for caching: (yaw, pitch, x, y) in fixed-point units.
type ReachKey = (i64, i64, i64, i64);

/// Voxel → index of a thumb posture whose tip lies in it.
type VoxelMap = std::collections::HashMap<(i32, i32, i32), usize>;

/// The 6 mm voxel of a point (palm frame) in the thumb's workspace map.
fn voxel(p: &Vector3<f64>) -> (i32, i32, i32) {
    let v = |x: f64| (x / 0.006).floor() as i32;
    (v(p.x), v(p.y), v(p.z))
}

impl<'a> Ctx<'a> {
    fn finger_parts(&self, part: Part) -> Vec<usize> {
        let links: Vec<LinkId> = self.link_set(part);
        self.prims
            .iter()
            .enumerate()
            .filter(|(_, p)| links.contains(&p.link))
            .map(|(i, _)| i)
            .collect()
    }

    fn link_set(&self, part: Part) -> Vec<LinkId> {
        // Every link whose parent joint belongs to the part.
        let joints: Vec<usize> = self
            .hand
            .joints(part)
            .iter()
            .map(|j| self.model.dofs[j.0])
            .collect();
        (0..self.model.links.len())
            .filter(|&l| {
                self.model.links[l]
                    .parent_joint
                    .is_some_and(|pj| joints.contains(&pj))
            })
            .map(LinkId)
            .collect()
    }

    /// Sets the closure `c` ∈ [0, 1] of a part's synergy in `q`.
    fn set_closure(&self, part: Part, c: f64, p: &Params, variant: usize, q: &mut [f64]) {
        let j = self.hand.joints(part);
        match part {
            Part::Thumb => {
                let posture = THUMB_POSTURES.get(variant).unwrap_or(&self.thumb_ik);
                for ((id, v), from) in j.iter().zip(posture).zip(self.thumb_from) {
                    q[id.0] = from + (v - from) * c;
                }
            }
            Part::Index | Part::Middle | Part::Ring => {
                let spread = match part {
                    Part::Index => p.spread,
                    Part::Ring => -p.spread,
                    _ => 0.0,
                };
                q[j[0].0] = spread;
                for (id, v) in j[1..].iter().zip(FINGER_SYNERGIES[variant]) {
                    q[id.0] = v * c;
                }
            }
            Part::Little => {
                q[j[0].0] = 0.4 * c;
                q[j[1].0] = -p.spread;
                for (id, v) in j[2..].iter().zip(FINGER_SYNERGIES[variant]) {
                    q[id.0] = v * c;
                }
            }
            _ => {}
        }
    }

    /// Distances of the primitives `idx` (after re-posing at `q`) to the object and the table.
    /// An object distance not below `below` may be reported as `f64::INFINITY`: callers that
    /// only compare it with a threshold pass that threshold (meshes then skip most probes;
    /// every comparison comes out as with the exact distance), the others `f64::INFINITY`.
    fn distances(
        &mut self,
        q: &[f64],
        idx: &[usize],
        palm: &Isometry3<f64>,
        below: f64,
    ) -> (f64, f64, usize, Point3<f64>) {
        let mut prims = Vec::new();
        hand_primitives(self.model, q, self.hand.palm, &mut prims);
        let mut best_obj = (f64::INFINITY, 0, Point3::origin());
        let mut best_table = f64::INFINITY;
        for &i in idx {
            let (d, w) = primitive_distance(
                &self.field,
                palm,
                &prims[i].pose,
                &self.probes[i],
                best_obj.0.min(below),
            );
            if d < best_obj.0 {
                best_obj = (d, i, w);
            }
            let t = palm * prims[i].pose;
            for p in &self.probes[i].0 {
                best_table = best_table.min((t * p).z - self.probes[i].1 - self.table_z);
            }
        }
        (best_obj.0, best_table, best_obj.1, best_obj.2)
    }

    /// Closes one part until it touches the object or the table; returns (closure, contact).
    fn close(
        &mut self,
        part: Part,
        p: &Params,
        variant: usize,
        palm: &Isometry3<f64>,
        q: &mut [f64],
    ) -> (f64, Option<ReferenceContact>) {
        let idx = self.finger_parts(part);
        let mut prev = 0.0;
        let steps = 25;
        for k in 1..=steps {
            let c = k as f64 / steps as f64;
            self.set_closure(part, c, p, variant, q);
            let (d_obj, d_tab, _, _) = self.distances(q, &idx, palm, 0.0);
            if d_obj <= 0.0 || d_tab <= 0.0 {
                // Bisect between prev and c.
                let (mut lo, mut hi) = (prev, c);
                for _ in 0..14 {
                    let mid = 0.5 * (lo + hi);
                    self.set_closure(part, mid, p, variant, q);
                    let (dob, dt, _, _) = self.distances(q, &idx, palm, 0.0);
                    if dob <= 0.0 || dt <= 0.0 {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                self.set_closure(part, lo, p, variant, q);
                let (dob, _dt, i, w) = self.distances(q, &idx, palm, f64::INFINITY);
                if dob < 1e-3 {
                    let point = self.field.project(&w);
                    let normal = -self.field.normal(&point);
                    return (
                        lo,
                        Some(ReferenceContact {
                            link: self.model.links[self.prims[i].link.0].name.clone(),
                            point,
                            normal,
                        }),
                    );
                }
                return (lo, None);
            }
            prev = c;
        }
        (1.0, None)
    }

    fn evaluate(&mut self, p: Params) -> Option<Candidate> {
        let rot = palm_rotation(p.yaw, p.pitch);
        let q = vec![0.0; self.model.num_dofs()];
        let all: Vec<usize> = (0..self.prims.len()).collect();
        // Lower the open hand to the gap, within what the arm reaches (and can still lift from).
        let (zlo, zhi) = self.reach(&rot, p.x, p.y)?;
        // Place the grasp point over the centre of mass + offset: palm origin = that − R g.
        let g = rot * self.grasp_point;
        let (cx, cy) = (self.com.x + p.x - g.x, self.com.y + p.y - g.y);
        let at = move |z: f64| Isometry3::from_parts(Translation3::new(cx, cy, z), rot);
        let clear = |ctx: &mut Self, z: f64, q: &[f64]| {
            let (d, t, _, _) = ctx.distances(q, &all, &at(z), p.gap);
            d >= p.gap && t >= 0.0
        };
        if !clear(self, zhi, &q) {
            return None;
        }
        let z = if clear(self, zlo, &q) {
            zlo
        } else {
            let (mut lo, mut hi) = (zlo, zhi);
            for _ in 0..16 {
                let mid = 0.5 * (lo + hi);
                if clear(self, mid, &q) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            hi
        };
        // The descent from the pre-grasp (5 cm above, hand open) must not touch anything.
        for k in 1..=10 {
            if !clear(self, z + 0.005 * k as f64, &q) {
                return None;
            }
        }
        let palm = at(z);
        let mut contacts = Vec::new();
        // Palm contact when lowered onto the object.
        let palm_idx: Vec<usize> = (0..self.prims.len())
            .filter(|&i| self.prims[i].link == self.hand.palm)
            .collect();
        let (dp, _, _, _) = self.distances(&q, &palm_idx, &palm, 1e-3);
        if dp < 1e-3 {
            let mut prims = Vec::new();
            hand_primitives(self.model, &q, self.hand.palm, &mut prims);
            let mut pts: Vec<Point3<f64>> = Vec::new();
            for &i in &palm_idx {
                let t = palm * prims[i].pose;
                for pr in &self.probes[i].0 {
                    let w = t * pr;
                    if self.field.sdf(&w) < 2e-3 && pts.iter().all(|o| (o - w).norm() > 0.01) {
                        pts.push(w);
                    }
                }
            }
            for w in pts.into_iter().take(4) {
                let point = self.field.project(&w);
                contacts.push(ReferenceContact {
                    link: self.model.links[self.hand.palm.0].name.clone(),
                    point,
                    normal: -self.field.normal(&point),
                });
            }
        }
        // Close each finger along each synergy and the thumb into each posture (independent
        // given the palm pose), then pick the best combination.
        let fingers = [Part::Index, Part::Middle, Part::Ring, Part::Little];
        let mut finger_res = Vec::new(); // [synergy][finger] -> (c, contact)
        for s in 0..FINGER_SYNERGIES.len() {
            let mut row = Vec::new();
            for &f in &fingers {
                let mut qq = q.clone();
                row.push(self.close(f, &p, s, &palm, &mut qq));
            }
            finger_res.push(row);
        }
        // The thumb: each fixed posture (independent of the fingers) ...
        let mut thumb_res: Vec<ThumbOption> = Vec::new();
        for (t, posture) in THUMB_POSTURES.iter().enumerate() {
            let mut qq = q.clone();
            let (closure, contact) = self.close(Part::Thumb, &p, t, &palm, &mut qq);
            thumb_res.push(ThumbOption {
                posture: *posture,
                closure,
                contact,
                variant: t,
                via: None,
            });
        }
        // ... and, per finger synergy, postures opposing the fingers (workspace lookup).
        let mut opposed = Vec::new();
        for row in &finger_res {
            opposed.push(self.opposing_thumbs(&p, &palm, &q, row));
        }
        let palm_name = self.model.links[self.hand.palm.0].name.clone();
        // Rank the combinations by a cheap proxy (contacts, and how well their normals
        // balance), then measure ε on the few most promising only: the exact hull costs ms.
        let mut combos: Vec<(f64, usize, &ThumbOption, Vec<ReferenceContact>)> = Vec::new();
        for (s, row) in finger_res.iter().enumerate() {
            for th in thumb_res.iter().chain(opposed[s].iter()) {
                let mut cs = contacts.clone();
                cs.extend(th.contact.clone());
                cs.extend(row.iter().filter_map(|r| r.1.clone()));
                if cs.len() < 2 {
                    continue;
                }
                let balance =
                    cs.iter().map(|c| c.normal).sum::<Vector3<f64>>().norm() / cs.len() as f64;
                let n = cs.iter().filter(|c| c.link != palm_name).count() as f64;
                let thumb = if th.contact.is_some() { 1.0 } else { 0.0 };
                combos.push((n + 2.0 * thumb - 2.0 * balance, s, th, cs));
            }
        }
        combos.sort_by(|a, b| b.0.total_cmp(&a.0));
        let mut best: Option<Candidate> = None;
        for (_, s, th, cs) in combos.into_iter().take(3) {
            let qc: Vec<crate::grasp::quality::GraspContact> = cs
                .iter()
                .map(|c| crate::grasp::quality::GraspContact::new(c.point, c.normal))
                .collect();
            let (force_closure, epsilon, signed, lift) =
                match self.metric.evaluate(&qc, &self.tscale) {
                    Ok(r) => (r.force_closure, r.epsilon, r.signed_distance, r.lift),
                    Err(_) => (false, 0.0, -1.0, 0.0),
                };
            let n = cs.iter().filter(|c| c.link != palm_name).count();
            // Contacts whose inward normal points up hold the object's weight by pressure
            // rather than friction alone; the palm pressing from above closes the cage.
            let support = cs.iter().filter(|c| c.normal.z > 0.2).count();
            let palm_touch = cs.iter().any(|c| c.link == palm_name);
            // Force closure first (ε, plus the lift capacity if weighted), then how close to it
            // (signed distance ≤ 0), then contacts, support, palm contact, and a centred hand.
            let score = if force_closure {
                1.0 + epsilon + self.cfg.lift_weight * lift
            } else {
                signed.max(-1.0)
            } + 0.01 * n as f64
                + 0.03 * support as f64
                + if palm_touch { 0.02 } else { 0.0 }
                - 0.5 * (p.x * p.x + p.y * p.y).sqrt();
            if best.as_ref().is_none_or(|b| score > b.score) {
                let row = &finger_res[s];
                let mut qq = q.clone();
                for (k, &f) in fingers.iter().enumerate() {
                    self.set_closure(f, row[k].0, &p, s, &mut qq);
                }
                let from = th.via.unwrap_or([0.0; 5]);
                for ((id, v), f) in self
                    .hand
                    .joints(Part::Thumb)
                    .iter()
                    .zip(th.posture)
                    .zip(from)
                {
                    qq[id.0] = f + (v - f) * th.closure;
                }
                best = Some(Candidate {
                    params: p,
                    synergy: s,
                    thumb: th.variant,
                    thumb_via: th.via,
                    palm,
                    q: qq,
                    contacts: cs,
                    score,
                });
            }
        }
        best
    }
}

/// Synthesises a reference grasp for `object` with the hand of `model`.
/// The palm's reach is checked by inverse kinematics with the object at its nominal place in
/// `scene` (the table height and position the tasks use). Returns up to `cfg.candidates`
/// distinct grasps, best first (by force-closure quality, then contacts).
pub fn synthesize_candidates(
    model: &RobotModel,
    hand: &HandLayout,
    object: &ObjectSpec,
    scene: &crate::SceneConfig,
    cfg: &SynthConfig,
) -> Result<Vec<ReferenceGrasp>> {
    let field = ObjectField::new(object);
    let com = object.center_of_mass();
    let (thumb_samples, thumb_workspace) = thumb_workspace(model, hand, 30_000);
    let mut prims = Vec::new();
    hand_primitives(model, &vec![0.0; model.num_dofs()], hand.palm, &mut prims);
    let probes = prims.iter().map(|p| probe_points(&p.shape)).collect();
    let gp = model.frame(hand.grasp_point);
    let grasp_point = if gp.body == hand.palm {
        gp.offset.translation.vector
    } else {
        Vector3::zeros()
    };
    let object_world = Isometry3::translation(
        scene.object_xy[0],
        scene.object_xy[1],
        scene.table_top_z - object.min_z(),
    );
    let carrier = hand
        .joints(Part::Arm)
        .iter()
        .chain(hand.joints(Part::Wrist))
        .copied()
        .collect();
    let mut ctx = Ctx {
        object_world,
        carrier,
        q_start: crate::GraspScene::default_initial_q(model, hand),
        reach_cache: Default::default(),
        placement_noise: (scene.object_xy_noise, scene.object_yaw_noise),
        thumb_ik: [0.0; 5],
        thumb_from: [0.0; 5],
        thumb_vias: thumb_postures(model, hand, cfg.thumb_via_samples, 11),
        thumb_samples,
        thumb_workspace,
        surface: object
            .surface_points(0.004)
            .into_iter()
            // Points of a part inside another part are not on the compound's surface.
            .filter(|pt| field.sdf(pt).abs() < 1e-3)
            .map(|pt| (pt, -field.normal(&pt)))
            .collect(),
        top: object
            .surface_points(0.005)
            .iter()
            .map(|p| p.z)
            .fold(f64::NEG_INFINITY, f64::max),
        metric: GraspQualityConfig {
            cone_edges: cfg.search_cone_edges,
            ..cfg.quality.clone()
        }
        .build()?,
        tscale: TorqueScale::of_object(object)?,
        grasp_point,
        model,
        hand,
        table_z: field.min_z(),
        field,
        com,
        cfg,
        prims,
        probes,
    };
    let mut pool: Vec<Candidate> = Vec::new();
    let mut evaluated = 0usize;
    let n_xy = (cfg.xy_half_range / cfg.xy_step).round() as i64;
    let yaw_lo = (cfg.yaw_center_deg - cfg.yaw_half_range_deg).to_radians();
    let yaw_hi = (cfg.yaw_center_deg + cfg.yaw_half_range_deg).to_radians();
    let n_yaw = cfg.yaw_steps.max(1);
    for yi in 0..n_yaw {
        let yaw = if n_yaw == 1 {
            0.5 * (yaw_lo + yaw_hi)
        } else {
            yaw_lo + (yaw_hi - yaw_lo) * yi as f64 / (n_yaw - 1) as f64
        };
        for &pitch_deg in &cfg.pitches_deg {
            for ix in -n_xy..=n_xy {
                for iy in -n_xy..=n_xy {
                    for &gap in &cfg.palm_gaps {
                        let p = Params {
                            x: ix as f64 * cfg.xy_step,
                            y: iy as f64 * cfg.xy_step,
                            yaw,
                            pitch: pitch_deg.to_radians(),
                            gap,
                            spread: 0.0,
                        };
                        evaluated += 1;
                        if let Some(c) = ctx.evaluate(p) {
                            pool.push(c);
                        }
                    }
                }
            }
        }
    }
    if pool.is_empty() {
        return Err(crate::TaskError::Invalid {
            what: format!("grasp synthesis for `{}`", object.name),
            message: "no palm pose within reach clears the object".into(),
        });
    }
    // Refine the best few seeds of the grid by seeded local random search.
    pool.sort_by(|a, b| b.score.total_cmp(&a.score));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(cfg.seed);
    // Refined pitches stay ≥ 0 unless negative ones (fingers tilted up) were asked for.
    let pitch_lo = cfg
        .pitches_deg
        .iter()
        .filter(|&&p| p < 0.0)
        .fold(0f64, |lo, &p| lo.min((p - 6.0).to_radians()))
        .max(-0.8);
    let seeds: Vec<Candidate> = pool.iter().take(cfg.refine_seeds.max(1)).cloned().collect();
    for start in seeds {
        let mut best = start;
        for _ in 0..cfg.refine_iterations {
            let mut p = best.params;
            p.x = (p.x + rng.gen_range(-0.006..0.006)).clamp(-cfg.xy_half_range, cfg.xy_half_range);
            p.y = (p.y + rng.gen_range(-0.006..0.006)).clamp(-cfg.xy_half_range, cfg.xy_half_range);
            p.yaw = (p.yaw + rng.gen_range(-0.15..0.15)).clamp(yaw_lo, yaw_hi);
            p.pitch = (p.pitch + rng.gen_range(-0.1..0.1)).clamp(pitch_lo, 0.8);
            p.gap = (p.gap + rng.gen_range(-0.004..0.004)).max(0.0);
            p.spread = (p.spread + rng.gen_range(-0.08..0.08)).clamp(-0.3, 0.3);
            evaluated += 1;
            if let Some(c) = ctx.evaluate(p) {
                if c.score > best.score {
                    best = c;
                }
            }
        }
        pool.push(best);
    }
    pool.sort_by(|a, b| b.score.total_cmp(&a.score));
    // Keep distinct candidates (palm poses at least 5 mm or 5° apart) that the arm reaches
    // wherever the scene's noise puts the object, best first.
    // (If none is, the best ones are kept anyway: the physics check will tell.)
    let mut kept: Vec<Candidate> = Vec::new();
    for robust_only in [true, false] {
        for c in &pool {
            let distinct = kept.iter().all(|k| {
                (k.palm.translation.vector - c.palm.translation.vector).norm() > 0.005
                    || k.palm.rotation.angle_to(&c.palm.rotation) > 5f64.to_radians()
                    || k.synergy != c.synergy
                    || k.thumb != c.thumb
            });
            if distinct && (!robust_only || ctx.reachable_under_noise(&c.palm)) {
                kept.push(c.clone());
            }
            if kept.len() >= cfg.candidates.max(1) {
                break;
            }
        }
        if !kept.is_empty() {
            break;
        }
    }
    Ok(kept
        .into_iter()
        .map(|c| finish(&mut ctx, object, c, evaluated))
        .collect())
}

fn finish(ctx: &mut Ctx, object: &ObjectSpec, best: Candidate, evaluated: usize) -> ReferenceGrasp {
    let model = ctx.model;
    let hand = ctx.hand;
    let fk = model.forward_kinematics(&best.q);
    let palm_inv = fk[hand.palm.0].inverse();
    let fingertips: Vec<(Part, Point3<f64>)> = hand
        .fingers
        .iter()
        .map(|f| {
            (
                f.part,
                best.palm * Point3::from((palm_inv * fk[f.tip.0]).translation.vector),
            )
        })
        .collect();
    let fingertip_distance = fingertips
        .iter()
        .map(|(p, t)| (*p, ctx.field.sdf(t)))
        .collect();
    // Deepest penetration of any hand primitive at the grasp.
    let all: Vec<usize> = (0..ctx.prims.len()).collect();
    let (d, _, _, _) = ctx.distances(&best.q, &all, &best.palm, f64::INFINITY);
    // Re-score the chosen grasp with the recorded metric.
    let final_metric = ctx.cfg.quality.build();
    let qc: Vec<crate::grasp::quality::GraspContact> = best
        .contacts
        .iter()
        .map(|c| crate::grasp::quality::GraspContact::new(c.point, c.normal))
        .collect();
    let (force_closure, epsilon, lift) = final_metric
        .and_then(|m| m.evaluate(&qc, &ctx.tscale))
        .map_or((false, 0.0, 0.0), |r| (r.force_closure, r.epsilon, r.lift));
    let joints = Part::ALL[1..]
        .iter()
        .flat_map(|p| hand.joints(*p).iter())
        .map(|j| (model.dof(*j).name.clone(), best.q[j.0]))
        .collect();
    let via: Vec<(String, f64)> = best.thumb_via.map_or_else(Vec::new, |v| {
        hand.joints(Part::Thumb)
            .iter()
            .zip(v)
            .map(|(j, x)| (model.dof(*j).name.clone(), x))
            .collect()
    });
    let via_note = if via.is_empty() {
        String::new()
    } else {
        " through a via posture".to_owned()
    };
    ReferenceGrasp {
        via,
        object: object.name.clone(),
        palm: best.palm,
        joints,
        fingertips,
        quality: ReferenceQuality {
            fingertip_distance_m: fingertip_distance,
            max_penetration_m: (-d).max(0.0),
            epsilon,
            force_closure,
            lift,
            contacts: best.contacts,
        },
        method: format!(
            "grid+refine: yaw {:.1}°, pitch {:.1}°, grasp-point offset ({:.3}, {:.3}) m, palm gap {:.3} m, finger synergy {}, thumb posture {}{via_note}, spread {:.2} rad; {evaluated} palm poses",
            best.params.yaw.to_degrees(),
            best.params.pitch.to_degrees(),
            best.params.x,
            best.params.y,
            best.params.gap,
            best.synergy,
            best.thumb,
            best.params.spread
        ),
    }
}
