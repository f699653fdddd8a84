//! What vt-tasks knows about the hand: which joints form which agent, which links sense touch,
//! where the fingertips and the grasp point are. This is the only place in the workspace that
//! names the Adroit hand's joints (docs/design.md §2); everything else is generic.

use crate::{Result, TaskError};
use serde::{Deserialize, Serialize};
use vt_sim::{JointId, LinkId, RobotModel};

/// The seven agents of the grasp phase (paper, "The Grasping Phase"), in a fixed order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Part {
    /// ARTx ARTy ARTz (slides) ARRx ARRy ARRz (hinges): 6 joints.
    Arm,
    /// WRJ1 WRJ0: 2 joints.
    Wrist,
    /// THJ4..THJ0: 5 joints.
    Thumb,
    /// FFJ3..FFJ0: 4 joints.
    Index,
    /// MFJ3..MFJ0: 4 joints.
    Middle,
    /// RFJ3..RFJ0: 4 joints.
    Ring,
    /// LFJ4..LFJ0: 5 joints.
    Little,
}

impl Part {
    /// All parts in agent order.
    pub const ALL: [Part; 7] = [
        Part::Arm,
        Part::Wrist,
        Part::Thumb,
        Part::Index,
        Part::Middle,
        Part::Ring,
        Part::Little,
    ];
    /// The five fingers, thumb first (the adjacency chain thumb–index–middle–ring–little).
    pub const FINGERS: [Part; 5] = [
        Part::Thumb,
        Part::Index,
        Part::Middle,
        Part::Ring,
        Part::Little,
    ];

    /// Lower-case name ("arm", "thumb", ...).
    pub fn name(self) -> &'static str {
        match self {
            Part::Arm => "arm",
            Part::Wrist => "wrist",
            Part::Thumb => "thumb",
            Part::Index => "index",
            Part::Middle => "middle",
            Part::Ring => "ring",
            Part::Little => "little",
        }
    }

    /// Whether the part is a finger.
    pub fn is_finger(self) -> bool {
        !matches!(self, Part::Arm | Part::Wrist)
    }

    /// The neighbouring fingers in the chain thumb–index–middle–ring–little (docs/design.md §2).
    pub fn adjacent(self) -> &'static [Part] {
        match self {
            Part::Thumb => &[Part::Index],
            Part::Index => &[Part::Thumb, Part::Middle],
            Part::Middle => &[Part::Index, Part::Ring],
            Part::Ring => &[Part::Middle, Part::Little],
            Part::Little => &[Part::Ring],
            _ => &[],
        }
    }

    fn joint_names(self) -> &'static [&'static str] {
        match self {
            Part::Arm => &["ARTx", "ARTy", "ARTz", "ARRx", "ARRy", "ARRz"],
            Part::Wrist => &["WRJ1", "WRJ0"],
            Part::Thumb => &["THJ4", "THJ3", "THJ2", "THJ1", "THJ0"],
            Part::Index => &["FFJ3", "FFJ2", "FFJ1", "FFJ0"],
            Part::Middle => &["MFJ3", "MFJ2", "MFJ1", "MFJ0"],
            Part::Ring => &["RFJ3", "RFJ2", "RFJ1", "RFJ0"],
            Part::Little => &["LFJ4", "LFJ3", "LFJ2", "LFJ1", "LFJ0"],
        }
    }

    /// The joints of a finger that curl it towards the palm (flexion), as opposed to the
    /// abduction/rotation joints that place it: the joints a squeeze tightens. Finger J2..J0;
    /// the thumb's THJ3 (towards the palm), THJ1 and THJ0 (its middle and distal joints).
    fn flexion_names(self) -> &'static [&'static str] {
        match self {
            Part::Thumb => &["THJ3", "THJ1", "THJ0"],
            Part::Index => &["FFJ2", "FFJ1", "FFJ0"],
            Part::Middle => &["MFJ2", "MFJ1", "MFJ0"],
            Part::Ring => &["RFJ2", "RFJ1", "RFJ0"],
            Part::Little => &["LFJ2", "LFJ1", "LFJ0"],
            _ => &[],
        }
    }

    /// (fingertip frame, [distal, middle, proximal] links) of a finger.
    fn finger_links(self) -> Option<(&'static str, [&'static str; 3])> {
        Some(match self {
            Part::Thumb => ("thtip", ["thdistal", "thmiddle", "thproximal"]),
            Part::Index => ("fftip", ["ffdistal", "ffmiddle", "ffproximal"]),
            Part::Middle => ("mftip", ["mfdistal", "mfmiddle", "mfproximal"]),
            Part::Ring => ("rftip", ["rfdistal", "rfmiddle", "rfproximal"]),
            Part::Little => ("lftip", ["lfdistal", "lfmiddle", "lfproximal"]),
            _ => return None,
        })
    }
}

/// A finger's frames and sensing links.
#[derive(Debug, Clone, PartialEq)]
pub struct Finger {
    /// Which finger.
    pub part: Part,
    /// Fingertip site (a pure frame on the distal link).
    pub tip: LinkId,
    /// Distal, middle and proximal links: the sensing links (paper: "contact force feedback
    /// from sensors on the finger").
    pub links: [LinkId; 3],
}

/// The hand's layout resolved against a loaded model.
#[derive(Debug, Clone, PartialEq)]
pub struct HandLayout {
    /// Joint ids of each part, in [`Part::ALL`] order.
    pub parts: Vec<(Part, Vec<JointId>)>,
    /// The palm link (where the robot is split for simulation).
    pub palm: LinkId,
    /// The grasp point frame: 4 cm below the palm centre along the palm normal (paper).
    pub grasp_point: LinkId,
    /// The palm centre frame.
    pub palm_center: LinkId,
    /// The fingers, thumb first.
    pub fingers: Vec<Finger>,
    /// The flexion joints of all fingers (see [`HandLayout::is_flexion`]).
    pub flexion: Vec<JointId>,
    /// The arm's vertical slide, along which a grasp is lifted ([`HandLayout::LIFT_JOINT`]).
    pub lift: JointId,
    /// The arm's rotation joints, held fixed in the approach phase (paper: "limited to
    /// three-dimensional translation"; [`HandLayout::ARM_ROTATION`]).
    pub arm_rotation: [JointId; 3],
}

impl HandLayout {
    /// Name of the palm link, where [`vt_sim::ArticulationSpec::base_link`] splits the robot.
    pub const PALM: &'static str = "palm";
    /// Name of the arm's vertical slide (Adroit's ARTy, world +z): the lift joint.
    pub const LIFT_JOINT: &'static str = "ARTy";
    /// Names of the arm's rotation joints.
    pub const ARM_ROTATION: [&'static str; 3] = ["ARRx", "ARRy", "ARRz"];

    /// Resolves every name against `model`; a model without them is not this hand.
    pub fn new(model: &RobotModel) -> Result<Self> {
        let missing = |what: &str, name: &str| TaskError::NotTheHand {
            model: model.source.clone(),
            what: format!("{what} `{name}`"),
        };
        let mut parts = Vec::new();
        for p in Part::ALL {
            let ids = p
                .joint_names()
                .iter()
                .map(|n| model.joint_id(n).map_err(|_| missing("joint", n)))
                .collect::<Result<Vec<_>>>()?;
            parts.push((p, ids));
        }
        let link = |n: &str| model.link_id(n).map_err(|_| missing("link", n));
        let mut fingers = Vec::new();
        for p in Part::FINGERS {
            let (tip, ls) = p.finger_links().expect("fingers have links");
            fingers.push(Finger {
                part: p,
                tip: link(tip)?,
                links: [link(ls[0])?, link(ls[1])?, link(ls[2])?],
            });
        }
        let mut flexion = Vec::new();
        for p in Part::FINGERS {
            for n in p.flexion_names() {
                flexion.push(model.joint_id(n).map_err(|_| missing("joint", n))?);
            }
        }
        let joint = |n: &str| model.joint_id(n).map_err(|_| missing("joint", n));
        let lift = joint(Self::LIFT_JOINT)?;
        let arm_rotation = [
            joint(Self::ARM_ROTATION[0])?,
            joint(Self::ARM_ROTATION[1])?,
            joint(Self::ARM_ROTATION[2])?,
        ];
        Ok(HandLayout {
            lift,
            arm_rotation,
            flexion,
            parts,
            palm: link(Self::PALM)?,
            grasp_point: link("grasp_point")?,
            palm_center: link("palm_center")?,
            fingers,
        })
    }

    /// The joints of a part.
    pub fn joints(&self, part: Part) -> &[JointId] {
        // `parts` holds every part, in `Part::ALL` order (built so by `new`).
        &self.parts[part as usize].1
    }

    /// A finger's layout (`None` for the arm and the wrist, which are not fingers).
    pub fn finger(&self, part: Part) -> Option<&Finger> {
        self.fingers.iter().find(|f| f.part == part)
    }

    /// The thumb's layout (always resolved).
    pub fn thumb(&self) -> &Finger {
        &self.fingers[0]
    }

    /// Whether `joint` curls a finger towards the palm (finger J2..J0, thumb THJ3, THJ1, THJ0):
    /// the joints a grip squeeze tightens; abduction and the thumb's rotation only place.
    pub fn is_flexion(&self, joint: JointId) -> bool {
        self.flexion.contains(&joint)
    }

    /// The joints of the hand proper (wrist excluded): the 22 finger joints.
    pub fn finger_joints(&self) -> impl Iterator<Item = JointId> + '_ {
        Part::FINGERS
            .iter()
            .flat_map(|p| self.joints(*p).iter().copied())
    }
}
