//! [`ContactForceSensor`]: the normal contact force on each sensing link, and per group of links
//! (e.g. per finger).
//!
//! This is the sensor of the paper's grasp phase: each finger agent observes "the magnitude of
//! contact force feedback from sensors on the finger" (paper, "The Grasping Phase"). One
//! reading per link keeps the spatial information (which phalanx touches), one reading per
//! group gives the per-finger magnitude the paper's agents see.

use crate::groups::Groups;
use crate::sensor::{check_len, check_unique_labels};
use crate::{Result, SensorError, TactileSensor};
use serde::{Deserialize, Serialize};
use vt_sim::{Body, Contact, LinkId, RobotModel};

/// Which bodies touching a sensing link count towards its reading.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TouchFilter {
    /// Count contacts with free objects (default: `true`; the thing being grasped).
    pub objects: bool,
    /// Count contacts with the table (default: `true`; a real skin feels the table too, and a
    /// policy should learn that pressing on the table is not holding the object).
    pub table: bool,
    /// Count contacts with other robot links (default: `false`). A contact between two sensing
    /// links counts for both (each feels the force, Newton's third law). Note that
    /// [`RapierSim`](vt_sim::RapierSim) does not simulate robot–robot contacts, so with it this
    /// changes nothing.
    pub robot_links: bool,
}

impl Default for TouchFilter {
    fn default() -> Self {
        Self::OBJECTS_AND_TABLE
    }
}

impl TouchFilter {
    /// Objects and the table (the default).
    pub const OBJECTS_AND_TABLE: TouchFilter = TouchFilter {
        objects: true,
        table: true,
        robot_links: false,
    };
    /// Free objects only: the table and the robot itself are not felt.
    pub const OBJECTS_ONLY: TouchFilter = TouchFilter {
        objects: true,
        table: false,
        robot_links: false,
    };
    /// Everything: objects, the table and other robot links.
    pub const EVERYTHING: TouchFilter = TouchFilter {
        objects: true,
        table: true,
        robot_links: true,
    };

    /// Whether a contact with `body` counts.
    #[inline]
    pub fn counts(&self, body: Body) -> bool {
        match body {
            Body::Object(_) => self.objects,
            Body::Table => self.table,
            Body::Link(_) => self.robot_links,
        }
    }
}

/// A group of readings that gets one extra reading, their sum (e.g. a finger: the readings of
/// its distal, middle and proximal links).
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GroupConfig {
    /// The group's reading label, e.g. "index" (default: empty, which is rejected).
    pub label: String,
    /// Labels of the readings summed by the group (default: none, which is rejected). For a
    /// [`ContactForceConfig`] these are link names, each one of its `links`; for a
    /// [`GroupedConfig`](crate::GroupedConfig), any labels of the wrapped sensor.
    pub members: Vec<String>,
}

/// Configuration of a [`ContactForceSensor`] by link names, resolved against a
/// [`RobotModel`] by [`build`](ContactForceConfig::build).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ContactForceConfig {
    /// The sensor's name in errors and logs (default: "contact_force").
    pub name: String,
    /// Names of the sensing links, in reading order; each link's reading is labelled with its
    /// name (default: none, which is rejected: the robot's layout is the caller's knowledge).
    pub links: Vec<String>,
    /// Groups of sensing links, each adding one reading after the link readings (default:
    /// none).
    pub groups: Vec<GroupConfig>,
    /// Which bodies are felt (default: [`TouchFilter::OBJECTS_AND_TABLE`]).
    pub touch: TouchFilter,
}

impl Default for ContactForceConfig {
    fn default() -> Self {
        Self {
            name: "contact_force".into(),
            links: Vec::new(),
            groups: Vec::new(),
            touch: TouchFilter::default(),
        }
    }
}

impl ContactForceConfig {
    /// Resolves the link names against `model`. Errors: an unknown name
    /// ([`SensorError::UnknownLink`]), a link without collision geometry
    /// ([`SensorError::NoCollision`]), a group member that is not a sensing link, and
    /// everything [`ContactForceSensor::new`] rejects.
    pub fn build(&self, model: &RobotModel) -> Result<ContactForceSensor> {
        let mut links = Vec::with_capacity(self.links.len());
        for name in &self.links {
            let id = model.link_id(name).map_err(|_| SensorError::UnknownLink {
                sensor: self.name.clone(),
                name: name.clone(),
                model: model.source.clone(),
            })?;
            if model.link(id).collisions.is_empty() {
                return Err(SensorError::NoCollision {
                    sensor: self.name.clone(),
                    name: name.clone(),
                    model: model.source.clone(),
                });
            }
            links.push(SensingLink {
                link: id,
                label: name.clone(),
            });
        }
        let mut groups = Vec::with_capacity(self.groups.len());
        for g in &self.groups {
            let mut members = Vec::with_capacity(g.members.len());
            for m in &g.members {
                let Some(pos) = self.links.iter().position(|l| l == m) else {
                    return Err(SensorError::UnknownMember {
                        sensor: self.name.clone(),
                        group: g.label.clone(),
                        member: m.clone(),
                    });
                };
                members.push(links[pos].link);
            }
            groups.push(LinkGroup {
                label: g.label.clone(),
                links: members,
            });
        }
        ContactForceSensor::new(self.name.clone(), links, groups, self.touch)
    }
}

/// A sensing link given by id, with the label of its reading.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SensingLink {
    /// The link (its own collision shapes are what is sensed; links attached to it by fixed
    /// joints are separate links with their own contacts).
    pub link: LinkId,
    /// The reading's label, e.g. "ffdistal".
    pub label: String,
}

/// A group of sensing links given by id.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LinkGroup {
    /// The group reading's label, e.g. "index".
    pub label: String,
    /// The member links; each must be a sensing link of the sensor.
    pub links: Vec<LinkId>,
}

const NO_SLOT: u32 = u32::MAX;

/// Normal contact force per sensing link and per group of links (N).
///
/// Readings, in order:
/// 1. for each sensing link `l`, `F_l = Σ |f_n|` over the contacts of that step whose robot
///    link is `l` and whose other body passes the [`TouchFilter`], where `f_n` is
///    [`Contact::normal_force`] (each contact is one (link, body) pair, its force already summed
///    over the pair's contact points);
/// 2. for each group `G`, `Σ_{l ∈ G} F_l`: the sum of the *magnitudes* of the normal forces on
///    the group's links. It is deliberately not the norm of the vector sum of the forces: a
///    finger pinching an object between two of its phalanges pushes hard, yet the vector sum of
///    its forces could be near zero. This is the per-finger "magnitude of contact force"
///    (paper, "The Grasping Phase").
///
/// Sums saturate at `f32::MAX`, so finite forces always give finite readings. A counted contact
/// whose force is negative, NaN or infinite is a [`SensorError::BadContactForce`] (a broken
/// simulation must not pass as a light touch); contacts of links that are not sensed, or with
/// bodies that are filtered out, are skipped without being looked at.
///
/// Cost: one table lookup per contact plus one add per group member; no allocation.
#[derive(Debug, Clone)]
pub struct ContactForceSensor {
    name: String,
    /// `slot[link.0]` = the reading index of a sensing link, or `NO_SLOT`.
    slot: Vec<u32>,
    labels: Vec<String>,
    links: Vec<LinkId>,
    groups: Groups,
    touch: TouchFilter,
}

impl ContactForceSensor {
    /// The largest link id accepted (ids index a dense lookup table).
    pub const MAX_LINK_ID: usize = (1 << 16) - 1;

    /// A sensor over `links` (reading order) with `groups`. Errors: no links
    /// ([`SensorError::NoReadings`]), a link listed twice, a link id above
    /// [`MAX_LINK_ID`](Self::MAX_LINK_ID), an empty group, a group member that is not a sensing
    /// link or that is listed twice in its group, two readings with the same label.
    pub fn new(
        name: impl Into<String>,
        links: Vec<SensingLink>,
        groups: Vec<LinkGroup>,
        touch: TouchFilter,
    ) -> Result<Self> {
        let name = name.into();
        if links.is_empty() {
            return Err(SensorError::NoReadings { sensor: name });
        }
        let max_id = links.iter().map(|l| l.link.0).max().unwrap_or(0);
        if max_id > Self::MAX_LINK_ID {
            return Err(SensorError::LinkIdTooLarge {
                sensor: name,
                link: max_id,
                max: Self::MAX_LINK_ID,
            });
        }
        let mut slot = vec![NO_SLOT; max_id + 1];
        for (i, l) in links.iter().enumerate() {
            if slot[l.link.0] != NO_SLOT {
                return Err(SensorError::DuplicateLink {
                    sensor: name,
                    label: l.label.clone(),
                    link: l.link.0,
                });
            }
            slot[l.link.0] = i as u32;
        }
        let mut members = Vec::with_capacity(groups.len());
        for g in &groups {
            if g.links.is_empty() {
                return Err(SensorError::EmptyGroup {
                    sensor: name,
                    group: g.label.clone(),
                });
            }
            let mut m = Vec::with_capacity(g.links.len());
            for l in &g.links {
                let s = slot.get(l.0).copied().unwrap_or(NO_SLOT);
                if s == NO_SLOT {
                    return Err(SensorError::UnknownMember {
                        sensor: name,
                        group: g.label.clone(),
                        member: format!("link id {}", l.0),
                    });
                }
                if m.contains(&(s as usize)) {
                    return Err(SensorError::DuplicateMember {
                        sensor: name,
                        group: g.label.clone(),
                        member: links[s as usize].label.clone(),
                    });
                }
                m.push(s as usize);
            }
            members.push(m);
        }
        let labels: Vec<String> = links
            .iter()
            .map(|l| l.label.clone())
            .chain(groups.iter().map(|g| g.label.clone()))
            .collect();
        check_unique_labels(&name, &labels)?;
        Ok(ContactForceSensor {
            name,
            slot,
            labels,
            links: links.iter().map(|l| l.link).collect(),
            groups: Groups::new(&members),
            touch,
        })
    }

    /// Number of link readings (they come first).
    pub fn num_links(&self) -> usize {
        self.links.len()
    }

    /// Number of group readings (they follow the link readings).
    pub fn num_groups(&self) -> usize {
        self.groups.len()
    }

    /// The sensing links, in reading order.
    pub fn links(&self) -> &[LinkId] {
        &self.links
    }

    /// The reading index of a sensing link.
    pub fn link_reading(&self, link: LinkId) -> Option<usize> {
        self.slot_of(link)
    }

    /// The reading index of a group, by label.
    pub fn group_reading(&self, label: &str) -> Option<usize> {
        self.labels[self.links.len()..]
            .iter()
            .position(|l| l == label)
            .map(|g| self.links.len() + g)
    }

    /// Which bodies are felt.
    pub fn touch(&self) -> TouchFilter {
        self.touch
    }

    #[inline]
    fn slot_of(&self, link: LinkId) -> Option<usize> {
        match self.slot.get(link.0) {
            Some(&s) if s != NO_SLOT => Some(s as usize),
            _ => None,
        }
    }
}

impl TactileSensor for ContactForceSensor {
    fn name(&self) -> &str {
        &self.name
    }

    fn len(&self) -> usize {
        self.labels.len()
    }

    fn labels(&self) -> Vec<String> {
        self.labels.clone()
    }

    fn read(&mut self, contacts: &[Contact], out: &mut [f32]) -> Result<()> {
        check_len(&self.name, self.labels.len(), out)?;
        let (per_link, per_group) = out.split_at_mut(self.links.len());
        per_link.fill(0.0);
        for c in contacts {
            let own = self.slot_of(c.link);
            let other = match c.other {
                Body::Link(l) if self.touch.robot_links && l != c.link => self.slot_of(l),
                _ => None,
            };
            if (own.is_none() && other.is_none()) || !self.touch.counts(c.other) {
                continue;
            }
            let f = c.normal_force;
            if !(f >= 0.0 && f.is_finite()) {
                per_link.fill(0.0);
                per_group.fill(0.0);
                return Err(SensorError::BadContactForce {
                    sensor: self.name.clone(),
                    link: c.link.0,
                    force: f,
                });
            }
            for s in [own, other].into_iter().flatten() {
                per_link[s] = (per_link[s] + f).min(f32::MAX);
            }
        }
        self.groups.sum(per_link, per_group);
        Ok(())
    }
}
