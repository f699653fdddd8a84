//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in vt-sensors. Every variant names the sensor (its
/// [`name`](crate::TactileSensor::name)) and carries the offending value, so that one line says
/// what to fix.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SensorError {
    /// The output buffer given to [`read`](crate::TactileSensor::read) has the wrong length.
    #[error("sensor `{sensor}`: output buffer holds {got} readings, expected {expected}")]
    WrongLength {
        /// The sensor.
        sensor: String,
        /// Its number of readings.
        expected: usize,
        /// The length of the buffer given.
        got: usize,
    },
    /// A link name is not in the robot model.
    #[error("sensor `{sensor}`: unknown link `{name}` in model {model:?}")]
    UnknownLink {
        /// The sensor.
        sensor: String,
        /// The name asked for.
        name: String,
        /// The model's source file.
        model: PathBuf,
    },
    /// A sensing link has no collision geometry, so it could never be touched and would always
    /// read 0 (usually a pure frame such as a fingertip site was named by mistake).
    #[error("sensor `{sensor}`: link `{name}` in model {model:?} has no collision geometry; nothing can touch it")]
    NoCollision {
        /// The sensor.
        sensor: String,
        /// The link.
        name: String,
        /// The model's source file.
        model: PathBuf,
    },
    /// A link id is too large to be a link of any realistic model (ids index a dense table).
    #[error("sensor `{sensor}`: link id {link} is larger than the maximum {max}")]
    LinkIdTooLarge {
        /// The sensor.
        sensor: String,
        /// The id.
        link: usize,
        /// The largest accepted id.
        max: usize,
    },
    /// The same link is listed twice as a sensing link.
    #[error("sensor `{sensor}`: link `{label}` (id {link}) is listed twice")]
    DuplicateLink {
        /// The sensor.
        sensor: String,
        /// The label of the second occurrence.
        label: String,
        /// The link id.
        link: usize,
    },
    /// Two readings have the same label, so they could not be told apart by name.
    #[error("sensor `{sensor}`: label `{label}` is used by two readings")]
    DuplicateLabel {
        /// The sensor.
        sensor: String,
        /// The label.
        label: String,
    },
    /// A sensor would have no readings at all.
    #[error("sensor `{sensor}`: no readings (list at least one sensing link)")]
    NoReadings {
        /// The sensor.
        sensor: String,
    },
    /// A group has no members.
    #[error("sensor `{sensor}`: group `{group}` has no members")]
    EmptyGroup {
        /// The sensor.
        sensor: String,
        /// The group.
        group: String,
    },
    /// A group member is not one of the sensor's readings (or sensing links).
    #[error(
        "sensor `{sensor}`: group `{group}`: member `{member}` is not a reading of this sensor"
    )]
    UnknownMember {
        /// The sensor.
        sensor: String,
        /// The group.
        group: String,
        /// The member as given (a label, a link name or a link id).
        member: String,
    },
    /// A group lists the same member twice (its force would be counted twice).
    #[error("sensor `{sensor}`: group `{group}`: member `{member}` is listed twice")]
    DuplicateMember {
        /// The sensor.
        sensor: String,
        /// The group.
        group: String,
        /// The member.
        member: String,
    },
    /// A label asked for is not among the sensor's labels.
    #[error("sensor `{sensor}`: no reading is labelled `{label}`")]
    UnknownLabel {
        /// The sensor.
        sensor: String,
        /// The label asked for.
        label: String,
    },
    /// A contact that the sensor counts carries a normal force that is negative, NaN or
    /// infinite: the simulator is broken (or exploded) and no reading would be meaningful.
    #[error("sensor `{sensor}`: contact on link id {link} has normal force {force} N (must be finite and >= 0)")]
    BadContactForce {
        /// The sensor.
        sensor: String,
        /// The link id of the contact.
        link: usize,
        /// The force reported (N).
        force: f32,
    },
    /// A configuration value is out of its valid range.
    #[error("sensor `{sensor}`: {parameter} = {value}: {message}")]
    InvalidParameter {
        /// The sensor.
        sensor: String,
        /// The configuration field, e.g. "NoisyConfig.sigma".
        parameter: &'static str,
        /// The value given.
        value: f64,
        /// The valid range.
        message: &'static str,
    },
    /// A reading index is out of range.
    #[error(
        "sensor `{sensor}`: reading index {index} is out of range (the sensor has {len} readings)"
    )]
    IndexOutOfRange {
        /// The sensor.
        sensor: String,
        /// The index given.
        index: usize,
        /// The sensor's number of readings.
        len: usize,
    },
    /// A scripted frame of a [`DummySensor`](crate::DummySensor) is malformed.
    #[error("sensor `{sensor}`: frame {frame}: {message}")]
    BadFrame {
        /// The sensor.
        sensor: String,
        /// The frame's index in the script.
        frame: usize,
        /// What is wrong with it.
        message: String,
    },
    /// A sensor failed a [`check_sensor`](crate::check_sensor) conformance check.
    #[error("sensor `{sensor}` fails conformance check `{check}`: {message}")]
    Conformance {
        /// The sensor.
        sensor: String,
        /// The check that failed.
        check: &'static str,
        /// What was observed.
        message: String,
    },
}

/// The crate's result type.
pub type Result<T, E = SensorError> = std::result::Result<T, E>;
