//! The thumb's options in synthesis: its workspace, its postures, and the thumb placements that oppose the fingers' contacts.

use super::*;

/// Closed postures of the thumb (THJ4, THJ3, THJ2, THJ1, THJ0; rad) the search may close to.
pub(super) const THUMB_POSTURES: [[f64; 5]; 9] = [
    [0.5, 1.0, 0.0, 0.3, -0.6],
    [1.0, 1.2, 0.0, 0.5, -0.5],
    [0.8, 1.3, 0.2, 0.0, -1.0],
    [1.0, 0.6, 0.2, 0.5, -0.3],
    [0.3, 0.6, 0.0, 0.3, -0.5],
    [0.3, 1.3, 0.0, 0.3, -0.5],
    [0.7, 0.8, 0.0, 0.3, -0.8],
    [1.0, 1.0, 0.0, 0.2, -1.2],
    [0.6, 1.2, -0.2, 0.5, -0.2],
];

/// A thumb posture tried by the search: closed by `closure` (0..1) to first `contact`;
/// `variant` indexes [`THUMB_POSTURES`], or is its length for a workspace posture.
#[derive(Debug, Clone)]
pub(super) struct ThumbOption {
    pub(super) posture: [f64; 5],
    pub(super) closure: f64,
    pub(super) contact: Option<ReferenceContact>,
    pub(super) variant: usize,
    /// The via posture the thumb closes through (none: straight from open).
    pub(super) via: Option<[f64; 5]>,
}

/// Samples the thumb's postures (seeded, uniform within its joint limits) and maps each voxel
/// its tip reaches (palm frame) to one sample (the first drawn).
pub(super) fn thumb_workspace(
    model: &RobotModel,
    hand: &HandLayout,
    samples: usize,
) -> (Vec<[f64; 5]>, VoxelMap) {
    let thumb = hand.joints(Part::Thumb);
    let tip = hand.thumb().tip;
    let postures = thumb_postures(model, hand, samples, 7);
    let mut q = vec![0.0; model.num_dofs()];
    let mut map = std::collections::HashMap::new();
    for (i, posture) in postures.iter().enumerate() {
        for (id, v) in thumb.iter().zip(posture) {
            q[id.0] = *v;
        }
        let fk = model.forward_kinematics(&q);
        let at = (fk[hand.palm.0].inverse() * fk[tip.0]).translation.vector;
        map.entry(voxel(&at)).or_insert(i);
    }
    (postures, map)
}

/// `n` thumb postures (THJ4..THJ0), uniform within its joint limits, drawn with `seed`.
pub(super) fn thumb_postures(
    model: &RobotModel,
    hand: &HandLayout,
    n: usize,
    seed: u64,
) -> Vec<[f64; 5]> {
    let limits = model.dof_limits();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let mut v = [0.0; 5];
            for (x, id) in v.iter_mut().zip(hand.joints(Part::Thumb)) {
                let (lo, hi) = limits[id.0];
                *x = if lo < hi { rng.gen_range(lo..hi) } else { lo };
            }
            v
        })
        .collect()
}

impl<'a> Ctx<'a> {
    /// Thumb postures opposing the fingers' contacts `row` (closures and contacts of index,
    /// middle, ring, little): surface points of the object whose inward normal opposes the
    /// fingers' mean push, and that the thumb tip reaches (a lookup in the sampled thumb
    /// workspace), ranked by opposition; each of the best few gives the posture of the sample
    /// that reaches it, closed to first contact like the fixed postures.
    /// Returns those that touch.
    pub(super) fn opposing_thumbs(
        &mut self,
        p: &Params,
        palm: &Isometry3<f64>,
        q: &[f64],
        row: &[(f64, Option<ReferenceContact>)],
    ) -> Vec<ThumbOption> {
        let cs: Vec<&ReferenceContact> = row.iter().filter_map(|r| r.1.as_ref()).collect();
        if cs.len() < 2 {
            return Vec::new();
        }
        let push = cs.iter().map(|c| c.normal).sum::<Vector3<f64>>();
        let Some(dir) = push.try_normalize(1e-9) else {
            return Vec::new();
        };
        let inv = palm.inverse();
        let mut targets: Vec<(f64, usize)> = Vec::new();
        for (pt, n_in) in &self.surface {
            let opposition = -n_in.dot(&dir);
            if opposition < 0.5 || pt.z < self.table_z + 0.008 {
                continue;
            }
            let local = inv * pt;
            if let Some(&sample) = self.thumb_workspace.get(&voxel(&local.coords)) {
                targets.push((opposition, sample));
            }
        }
        targets.sort_by(|a, b| b.0.total_cmp(&a.0));
        targets.dedup_by_key(|t| t.1);
        let [distal, middle, _] = self.hand.thumb().links;
        let tip_names = [distal, middle].map(|l| self.model.links[l.0].name.as_str());
        let opposes = |c: &ReferenceContact| {
            -c.normal.dot(&dir) >= 0.5 && tip_names.contains(&c.link.as_str())
        };
        let mut out = Vec::new();
        for &(_, sample) in targets.iter().take(3) {
            self.thumb_ik = self.thumb_samples[sample];
            let straight = self.thumb_option(p, palm, q, None);
            if !straight.contact.as_ref().is_some_and(opposes) {
                if let Some(via) = self.thumb_via(p, palm, q, &opposes) {
                    out.push(via);
                    continue;
                }
            }
            if straight.contact.is_some() {
                out.push(straight);
            }
        }
        out
    }

    /// Closes the thumb to the posture `thumb_ik` (from open, or through `via`).
    pub(super) fn thumb_option(
        &mut self,
        p: &Params,
        palm: &Isometry3<f64>,
        q: &[f64],
        via: Option<[f64; 5]>,
    ) -> ThumbOption {
        self.thumb_from = via.unwrap_or([0.0; 5]);
        let mut qq = q.to_vec();
        let (closure, contact) = self.close(Part::Thumb, p, THUMB_POSTURES.len(), palm, &mut qq);
        self.thumb_from = [0.0; 5];
        ThumbOption {
            posture: self.thumb_ik,
            closure,
            contact,
            variant: THUMB_POSTURES.len(),
            via,
        }
    }

    /// The first via posture ([`SynthConfig::thumb_via_samples`]) through which the thumb
    /// reaches the posture `thumb_ik` with a contact that `opposes`: the path open → via stays
    /// clear (3 mm) of the object and the table, via → target closes to first contact.
    pub(super) fn thumb_via(
        &mut self,
        p: &Params,
        palm: &Isometry3<f64>,
        q: &[f64],
        opposes: &dyn Fn(&ReferenceContact) -> bool,
    ) -> Option<ThumbOption> {
        let idx = self.finger_parts(Part::Thumb);
        let joints = self.hand.joints(Part::Thumb);
        let mut qq = q.to_vec();
        for k in 0..self.thumb_vias.len() {
            let via = self.thumb_vias[k];
            let clear = (1..=10).all(|s| {
                let c = s as f64 / 10.0;
                for (id, v) in joints.iter().zip(via) {
                    qq[id.0] = v * c;
                }
                let (d_obj, d_tab, _, _) = self.distances(&qq, &idx, palm, 0.003);
                d_obj > 0.003 && d_tab > 0.003
            });
            if !clear {
                continue;
            }
            let option = self.thumb_option(p, palm, q, Some(via));
            if option.contact.as_ref().is_some_and(opposes) {
                return Some(option);
            }
        }
        None
    }
}
