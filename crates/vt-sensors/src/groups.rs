//! Sums of readings over groups of readings: the shared arithmetic behind the group readings of
//! [`ContactForceSensor`](crate::ContactForceSensor) and the [`Grouped`](crate::Grouped)
//! decorator.

/// Groups of reading indices, flattened so that summing allocates nothing.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Groups {
    /// Member indices of all groups, group after group.
    members: Vec<u32>,
    /// `ends[g]` is one past the last member of group `g` in `members`.
    ends: Vec<u32>,
}

impl Groups {
    /// Builds the table from member lists (already validated: indices < the readings' length,
    /// each list non-empty, and below `u32::MAX` entries in total).
    pub(crate) fn new(groups: &[Vec<usize>]) -> Self {
        let mut members = Vec::new();
        let mut ends = Vec::with_capacity(groups.len());
        for g in groups {
            members.extend(g.iter().map(|&i| i as u32));
            ends.push(members.len() as u32);
        }
        Groups { members, ends }
    }

    /// Number of groups.
    pub(crate) fn len(&self) -> usize {
        self.ends.len()
    }

    /// `out[g]` = the sum of `readings` over group `g`'s members, saturated at `f32::MAX` so
    /// that finite readings give a finite sum. `out.len()` must equal [`len`](Self::len).
    pub(crate) fn sum(&self, readings: &[f32], out: &mut [f32]) {
        let mut start = 0usize;
        for (o, &end) in out.iter_mut().zip(&self.ends) {
            let end = end as usize;
            let mut s = 0.0f32;
            for &m in &self.members[start..end] {
                s += readings[m as usize];
            }
            *o = s.min(f32::MAX);
            start = end;
        }
    }
}
