//! The reference-grasp file format, `assets/grasps/<object>.toml`: the palm pose in the object
//! frame, the 24 hand joint angles, the five fingertip targets and the grasp's quality.
//!
//! ```toml
//! object = "ball"
//! method = "grid+refine: ..."       # how it was found
//! [palm]                            # palm link frame in the object frame
//! position = [0.0, -0.01, 0.06]     # m
//! rpy = [1.5708, 0.0, 0.0]          # roll-pitch-yaw (rad), URDF convention
//! [joints]                          # rad, the wrist and the 22 finger joints, by name
//! WRJ1 = 0.0
//! ...
//! [via]                             # optional: a posture the closing passes through (rad)
//! THJ4 = -0.8
//! [fingertips]                      # fingertip targets in the object frame (m)
//! thumb = [0.03, 0.0, 0.02]
//! ...
//! [quality]
//! force_closure = true
//! epsilon = 0.12                    # Ferrari–Canny ε (dimensionless; see quality.rs)
//! lift = 0.4                        # upward force at the centre of mass per unit normal force
//! max_penetration_m = 0.0004
//! fingertip_distance_m = { thumb = 0.0, index = 0.002, ... }   # fingertip to surface (m)
//! [[quality.contacts]]              # the contacts the metric used
//! link = "ffdistal"
//! point = [..]                      # object frame (m)
//! normal = [..]                     # inward unit normal
//! ```

use crate::task::hand::Part;
use crate::{Result, TaskError};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// One contact of a reference grasp, as its file stores it (the link touching; the metric's
/// own contact type is [`crate::grasp::quality::GraspContact`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceContact {
    /// The hand link touching.
    pub link: String,
    /// Contact point on the object surface, object frame (m).
    pub point: Point3<f64>,
    /// Inward unit normal (into the object), object frame.
    pub normal: Vector3<f64>,
}

/// How good a reference grasp is, as its file records it (computed by
/// [`crate::grasp::quality::GraspQuality`] and the geometry checks).
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceQuality {
    /// Fingertip-to-surface signed distance per finger (m).
    pub fingertip_distance_m: Vec<(Part, f64)>,
    /// Deepest penetration of any hand link into the object (m, ≥ 0).
    pub max_penetration_m: f64,
    /// Ferrari–Canny ε.
    pub epsilon: f64,
    /// Whether the contacts are force closure.
    pub force_closure: bool,
    /// Lift capacity ([`crate::grasp::quality::QualityReport::lift`]): upward force at the centre of
    /// mass per unit total normal force; holding a weight W takes a total normal force W / lift.
    pub lift: f64,
    /// The contacts.
    pub contacts: Vec<ReferenceContact>,
}

/// A single static reference grasp (paper: "a single static reference grasp" per object).
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceGrasp {
    /// The object's name.
    pub object: String,
    /// The palm link's pose in the object frame.
    pub palm: Isometry3<f64>,
    /// The 24 hand joint angles (wrist 2 + fingers 22), by joint name (rad).
    pub joints: Vec<(String, f64)>,
    /// A posture the closing passes through, by joint name (rad; a subset of `joints`, empty
    /// for most grasps): a finger with joints here closes from open to its via angles, then to
    /// its reference angles, instead of along the straight line in joint space that would run
    /// into the object (the water bottle's thumb). Its other joints pass the midpoint of
    /// their straight line at the via.
    pub via: Vec<(String, f64)>,
    /// Fingertip targets in the object frame (m), thumb first.
    pub fingertips: Vec<(Part, Point3<f64>)>,
    /// Quality record.
    pub quality: ReferenceQuality,
    /// How the grasp was found.
    pub method: String,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PalmFile {
    position: [f64; 3],
    rpy: [f64; 3],
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ContactFile {
    link: String,
    point: [f64; 3],
    normal: [f64; 3],
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct QualityFile {
    force_closure: bool,
    epsilon: f64,
    /// Absent in files written before it was recorded: 0.
    #[serde(default)]
    lift: f64,
    max_penetration_m: f64,
    fingertip_distance_m: BTreeMap<String, f64>,
    #[serde(default)]
    contacts: Vec<ContactFile>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct GraspFile {
    object: String,
    #[serde(default)]
    method: String,
    palm: PalmFile,
    joints: BTreeMap<String, f64>,
    /// Absent for grasps closing straight from open.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    via: BTreeMap<String, f64>,
    fingertips: BTreeMap<String, [f64; 3]>,
    quality: QualityFile,
}

fn part_by_name(name: &str) -> Option<Part> {
    Part::FINGERS.into_iter().find(|p| p.name() == name)
}

impl ReferenceGrasp {
    /// The joint angle of a named joint, if the grasp sets it.
    pub fn joint(&self, name: &str) -> Option<f64> {
        self.joints.iter().find(|(n, _)| n == name).map(|(_, v)| *v)
    }

    /// The fingertip target of a finger.
    pub fn fingertip(&self, part: Part) -> Option<Point3<f64>> {
        self.fingertips
            .iter()
            .find(|(p, _)| *p == part)
            .map(|(_, v)| *v)
    }

    /// Serialises to the TOML format above.
    pub fn to_toml(&self) -> String {
        let (r, p, y) = self.palm.rotation.euler_angles();
        let t = self.palm.translation.vector;
        let file = GraspFile {
            object: self.object.clone(),
            method: self.method.clone(),
            palm: PalmFile {
                position: [t.x, t.y, t.z],
                rpy: [r, p, y],
            },
            joints: self.joints.iter().cloned().collect(),
            via: self.via.iter().cloned().collect(),
            fingertips: self
                .fingertips
                .iter()
                .map(|(p, v)| (p.name().to_owned(), [v.x, v.y, v.z]))
                .collect(),
            quality: QualityFile {
                force_closure: self.quality.force_closure,
                epsilon: self.quality.epsilon,
                lift: self.quality.lift,
                max_penetration_m: self.quality.max_penetration_m,
                fingertip_distance_m: self
                    .quality
                    .fingertip_distance_m
                    .iter()
                    .map(|(p, d)| (p.name().to_owned(), *d))
                    .collect(),
                contacts: self
                    .quality
                    .contacts
                    .iter()
                    .map(|c| ContactFile {
                        link: c.link.clone(),
                        point: [c.point.x, c.point.y, c.point.z],
                        normal: [c.normal.x, c.normal.y, c.normal.z],
                    })
                    .collect(),
            },
        };
        toml::to_string(&file).expect("a grasp always serialises")
    }

    /// Parses the TOML format; `path` names the file in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        let bad = |element: &str, message: String| TaskError::Config {
            path: path.to_owned(),
            element: element.to_owned(),
            message,
        };
        let f: GraspFile = toml::from_str(text).map_err(|e| {
            let line = e.span().map_or(0, |s| {
                text[..s.start.min(text.len())].lines().count().max(1)
            });
            bad(&format!("line {line}"), e.message().to_owned())
        })?;
        let finite = |what: &str, v: &[f64]| {
            if v.iter().all(|x| x.is_finite()) {
                Ok(())
            } else {
                Err(bad(what, format!("{v:?} is not finite")))
            }
        };
        finite("palm.position", &f.palm.position)?;
        finite("palm.rpy", &f.palm.rpy)?;
        for (k, v) in &f.joints {
            finite(&format!("joints.{k}"), &[*v])?;
        }
        for (k, v) in &f.via {
            finite(&format!("via.{k}"), &[*v])?;
            if !f.joints.contains_key(k) {
                return Err(bad(
                    &format!("via.{k}"),
                    "a via angle for a joint that `joints` does not set".into(),
                ));
            }
        }
        if f.joints.len() != 24 {
            return Err(bad(
                "joints",
                format!(
                    "a reference grasp sets the 24 hand joints, this one sets {}",
                    f.joints.len()
                ),
            ));
        }
        let mut fingertips = Vec::new();
        for p in Part::FINGERS {
            let v = f
                .fingertips
                .get(p.name())
                .ok_or_else(|| bad("fingertips", format!("missing `{}`", p.name())))?;
            finite(&format!("fingertips.{}", p.name()), v)?;
            fingertips.push((p, Point3::from(*v)));
        }
        if let Some(k) = f.fingertips.keys().find(|k| part_by_name(k).is_none()) {
            return Err(bad("fingertips", format!("unknown finger `{k}`")));
        }
        let mut contacts = Vec::new();
        for (i, c) in f.quality.contacts.iter().enumerate() {
            finite(
                &format!("quality.contacts[{i}]"),
                &[c.point, c.normal].concat(),
            )?;
            let n = Vector3::from(c.normal);
            if (n.norm() - 1.0).abs() > 1e-3 {
                return Err(bad(
                    &format!("quality.contacts[{i}].normal"),
                    format!("{n:?} is not a unit vector"),
                ));
            }
            contacts.push(ReferenceContact {
                link: c.link.clone(),
                point: Point3::from(c.point),
                normal: n,
            });
        }
        let [r, p, y] = f.palm.rpy;
        Ok(ReferenceGrasp {
            object: f.object,
            palm: Isometry3::from_parts(
                Translation3::from(Vector3::from(f.palm.position)),
                UnitQuaternion::from_euler_angles(r, p, y),
            ),
            joints: f.joints.into_iter().collect(),
            via: f.via.into_iter().collect(),
            fingertips,
            quality: ReferenceQuality {
                fingertip_distance_m: f
                    .quality
                    .fingertip_distance_m
                    .iter()
                    .filter_map(|(k, v)| part_by_name(k).map(|p| (p, *v)))
                    .collect(),
                max_penetration_m: f.quality.max_penetration_m,
                epsilon: f.quality.epsilon,
                lift: f.quality.lift,
                force_closure: f.quality.force_closure,
                contacts,
            },
            method: f.method,
        })
    }

    /// Reads a grasp file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| TaskError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Writes the grasp file atomically (temp file in the same directory, then rename).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        crate::io::write_atomic(path.as_ref(), self.to_toml().as_bytes())
    }

    /// Measures the grasp's recorded contacts again with `metric` on `object` (torques about
    /// its centre of mass, [`crate::grasp::quality::TorqueScale::of_object`]): force closure, ε and the
    /// lift capacity, to check a file or to fill in what an older file lacks.
    pub fn measure(
        &self,
        object: &vt_sim::ObjectSpec,
        metric: &crate::grasp::quality::GraspQualityConfig,
    ) -> Result<crate::grasp::quality::QualityReport> {
        let contacts: Vec<crate::grasp::quality::GraspContact> = self
            .quality
            .contacts
            .iter()
            .map(|c| crate::grasp::quality::GraspContact::new(c.point, c.normal))
            .collect();
        metric.build()?.evaluate(
            &contacts,
            &crate::grasp::quality::TorqueScale::of_object(object)?,
        )
    }
}
