//! The paper's own numbers: Tables 1–4 as printed, for the report's columns beside ours.

use super::*;

/// The paper's Table 1: success averaged over the 8 objects, per method.
pub const PAPER_TABLE1: [(&str, f64); 5] = [
    ("vt-magic", 0.86),
    ("vt-sapg", 0.75),
    ("vt-sappo", 0.74),
    ("sapg", 0.70),
    ("sappo", 0.72),
];

/// The paper's Table 4 (ablations): success averaged over the 8 objects.
pub const PAPER_TABLE4: [(&str, f64); 3] = [
    ("vt-magic", 0.86),
    ("vt-magic-nf", 0.82),
    ("vt-magic-mlp", 0.77),
];

/// The methods of the paper's Table 2, in its row order.
pub const TABLE2_METHODS: [&str; 5] = ["sapg", "sappo", "vt-sapg", "vt-sappo", "vt-magic"];

/// The methods of the paper's Table 3, in its row order.
pub const TABLE3_METHODS: [&str; 3] = ["vt-magic-nf", "vt-magic-mlp", "vt-magic"];

/// The objects of the paper's Fig. 4, in its row order.
pub const FIG4_OBJECTS: [&str; 4] = ["ball", "rubber_duck", "water_bottle", "hammer"];

/// The paper's Tables 2 and 3 as printed: per method its x, y and z rows, the cells in the
/// order of [`PAPER_OBJECTS`] (the paper's column order): displacement in cm, `Fall`, and for
/// the water bottle the shakes survived.
pub(super) const PAPER_SHAKE: [(&str, [&str; 3]); 7] = [
    (
        "sapg",
        [
            "0.548 Fall Fall 0.628 Fall Fall Fall 0",
            "Fall 1.933 Fall Fall Fall Fall Fall 0",
            "0.340 Fall Fall 0.858 Fall 0.608 Fall 0",
        ],
    ),
    (
        "sappo",
        [
            "Fall Fall Fall 1.205 6.707 Fall Fall 1",
            "1.591 6.657 Fall Fall 1.435 2.670 Fall 2",
            "0.415 1.495 Fall 1.118 1.390 7.723 Fall 2",
        ],
    ),
    (
        "vt-sapg",
        [
            "0.495 Fall Fall 1.216 1.632 Fall Fall 0",
            "0.698 2.619 4.840 1.795 1.615 Fall Fall 0",
            "0.265 0.867 Fall 1.497 1.756 Fall Fall 0",
        ],
    ),
    (
        "vt-sappo",
        [
            "Fall Fall Fall 1.974 4.201 10.907 Fall 0",
            "Fall 4.742 2.684 2.395 1.882 2.516 Fall 0",
            "Fall Fall Fall Fall 1.824 0.751 1.433 0",
        ],
    ),
    (
        "vt-magic",
        [
            "0.458 1.862 3.006 0.639 1.557 2.666 1.349 1",
            "0.826 2.228 2.986 1.551 1.468 2.618 1.598 3",
            "0.175 0.584 Fall 0.479 0.609 0.894 0.605 6",
        ],
    ),
    (
        "vt-magic-nf",
        [
            "2.380 3.018 Fall 1.549 1.568 3.629 0.903 1",
            "1.125 Fall 3.612 Fall 1.256 1.658 Fall 1",
            "1.311 0.852 0.550 0.601 0.618 Fall 0.621 1",
        ],
    ),
    (
        "vt-magic-mlp",
        [
            "1.194 Fall Fall 1.275 1.604 4.079 Fall 0",
            "1.029 1.885 Fall Fall 1.596 Fall Fall 0",
            "0.835 0.874 1.094 0.523 0.957 Fall Fall 0",
        ],
    ),
];

/// A cell of the paper's Tables 2 and 3.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PaperShake {
    /// Maximum displacement (cm).
    Cm(f64),
    /// The object fell.
    Fall,
    /// Water bottle: shakes survived.
    Times(u32),
}

impl std::fmt::Display for PaperShake {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PaperShake::Cm(x) => write!(f, "{x:.3}"),
            PaperShake::Fall => f.write_str("Fall"),
            PaperShake::Times(n) => write!(f, "{n} Times"),
        }
    }
}

/// The paper's shake figure for `method` on `object` along `axis` (0 = x), if it has one.
pub fn paper_shake(method: &str, object: &str, axis: usize) -> Option<PaperShake> {
    let col = PAPER_OBJECTS.iter().position(|o| *o == object)?;
    let (_, rows) = PAPER_SHAKE.iter().find(|(m, _)| *m == method)?;
    let cell = rows.get(axis)?.split_whitespace().nth(col)?;
    if cell == "Fall" {
        Some(PaperShake::Fall)
    } else if object == "water_bottle" {
        cell.parse().ok().map(PaperShake::Times)
    } else {
        cell.parse().ok().map(PaperShake::Cm)
    }
}

/// The paper's average success of `method` in `table` ([`PAPER_TABLE1`] or [`PAPER_TABLE4`]).
pub(super) fn paper_success(table: &[(&str, f64)], method: &str) -> Option<f64> {
    table.iter().find(|(m, _)| *m == method).map(|(_, s)| *s)
}
