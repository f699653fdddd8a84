//! [`Grouped`]: sums of the wrapped sensor's readings over groups, e.g. per finger.

use crate::groups::Groups;
use crate::sensor::{check_len, check_unique_labels};
use crate::{GroupConfig, Result, SensorError, TactileSensor};
use serde::{Deserialize, Serialize};
use vt_sim::Contact;

/// Configuration of [`Grouped`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GroupedConfig {
    /// The groups; members are labels of the wrapped sensor's readings (default: none, which
    /// is rejected).
    pub groups: Vec<GroupConfig>,
    /// Keep the wrapped sensor's readings before the group readings (default: `true`; `false`
    /// reads the group sums only).
    pub keep_inner: bool,
}

impl Default for GroupedConfig {
    fn default() -> Self {
        Self {
            groups: Vec::new(),
            keep_inner: true,
        }
    }
}

impl GroupedConfig {
    /// Wraps `inner`. Errors: no groups, an empty group, a member that is not a label of
    /// `inner` or that is listed twice, a group label that repeats a label.
    pub fn build<S: TactileSensor>(&self, inner: S) -> Result<Grouped<S>> {
        let name = format!("grouped({})", inner.name());
        if self.groups.is_empty() {
            return Err(SensorError::NoReadings { sensor: name });
        }
        let inner_labels = inner.labels();
        let mut members = Vec::with_capacity(self.groups.len());
        for g in &self.groups {
            if g.members.is_empty() {
                return Err(SensorError::EmptyGroup {
                    sensor: name,
                    group: g.label.clone(),
                });
            }
            let mut m = Vec::with_capacity(g.members.len());
            for label in &g.members {
                let Some(i) = inner_labels.iter().position(|l| l == label) else {
                    return Err(SensorError::UnknownMember {
                        sensor: name,
                        group: g.label.clone(),
                        member: label.clone(),
                    });
                };
                if m.contains(&i) {
                    return Err(SensorError::DuplicateMember {
                        sensor: name,
                        group: g.label.clone(),
                        member: label.clone(),
                    });
                }
                m.push(i);
            }
            members.push(m);
        }
        let group_labels: Vec<String> = self.groups.iter().map(|g| g.label.clone()).collect();
        let labels: Vec<String> = if self.keep_inner {
            inner_labels.iter().cloned().chain(group_labels).collect()
        } else {
            group_labels
        };
        check_unique_labels(&name, &labels)?;
        let scratch = if self.keep_inner {
            Vec::new()
        } else {
            vec![0.0; inner_labels.len()]
        };
        Ok(Grouped {
            inner_len: inner_labels.len(),
            inner,
            name,
            labels,
            groups: Groups::new(&members),
            keep_inner: self.keep_inner,
            scratch,
        })
    }
}

/// Group sums over the wrapped sensor's readings: one reading per group, the sum of its
/// members' readings (saturated at `f32::MAX`), after the wrapped sensor's readings (or
/// instead of them, see [`GroupedConfig::keep_inner`]).
///
/// Why, when [`ContactForceSensor`](crate::ContactForceSensor) has groups of its own: decorators
/// below `Grouped` act on the link readings before they are summed, so a finger's magnitude is
/// the sum of its *noisy* (or dead) links, consistent with the link readings an agent sees,
/// e.g. `Grouped(Noisy(ContactForceSensor over links))`.
#[derive(Debug, Clone)]
pub struct Grouped<S = Box<dyn TactileSensor>> {
    inner: S,
    inner_len: usize,
    name: String,
    labels: Vec<String>,
    groups: Groups,
    keep_inner: bool,
    /// The inner readings when they are not kept (allocated once at build).
    scratch: Vec<f32>,
}

super::shared::wrapper_accessors!(Grouped);

impl<S: TactileSensor> TactileSensor for Grouped<S> {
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
        if self.keep_inner {
            let (inner, groups) = out.split_at_mut(self.inner_len);
            self.inner.read(contacts, inner)?;
            self.groups.sum(inner, groups);
        } else {
            self.inner.read(contacts, &mut self.scratch)?;
            self.groups.sum(&self.scratch, out);
        }
        Ok(())
    }
    fn reset(&mut self, seed: u64) {
        self.inner.reset(seed);
    }
}
