//! The devices crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong with a device. Each names the device (its backend string, as in
/// the rig file's `[devices]`) and, where there is one, what to try.
#[derive(Debug, thiserror::Error)]
pub enum DeviceError {
    /// The device could not be opened.
    #[error("{device}: cannot open it: {reason}; {fix}")]
    Open {
        /// The device.
        device: String,
        /// Why.
        reason: String,
        /// What to try.
        fix: String,
    },
    /// The device did not answer in time.
    #[error("{device}: no answer within {waited_ms} ms while {action}; {fix}")]
    Timeout {
        /// The device.
        device: String,
        /// What was being done.
        action: String,
        /// How long it waited.
        waited_ms: u64,
        /// What to try.
        fix: String,
    },
    /// The device went away (unplugged, port closed, window closed, end of the recording).
    #[error("{device}: gone: {reason}; {fix}")]
    Gone {
        /// The device.
        device: String,
        /// What was seen.
        reason: String,
        /// What to try.
        fix: String,
    },
    /// The device answered something that breaks its protocol.
    #[error("{device}: protocol error: {reason}")]
    Protocol {
        /// The device.
        device: String,
        /// What was wrong.
        reason: String,
    },
    /// The device speaks another protocol version than this driver.
    #[error(
        "{device}: speaks protocol version {found}, this driver speaks {expected}; flash the firmware from this release (see README, \"IR LED board\")"
    )]
    Version {
        /// The device.
        device: String,
        /// Its version.
        found: u8,
        /// The driver's.
        expected: u8,
    },
    /// A value handed to a device is out of its range.
    #[error("{device}: {field} = {value} is out of range: {fix}")]
    InvalidValue {
        /// The device.
        device: String,
        /// What was set.
        field: String,
        /// The value given.
        value: String,
        /// The valid range.
        fix: String,
    },
    /// The backend was not compiled into this build.
    #[error(
        "{device}: this build has no `{feature}` backend; build with `--features {feature}` (cargo feature of shadowless-devices)"
    )]
    NotBuilt {
        /// The device.
        device: String,
        /// The cargo feature that brings it.
        feature: &'static str,
    },
    /// A file could not be read or written.
    #[error("{}: {action}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done.
        action: &'static str,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A frame could not be written.
    #[error(transparent)]
    Write(#[from] base::BaseError),
    /// The simulated rig failed.
    #[cfg(feature = "sim")]
    #[error("simulated rig: {0}")]
    Sim(#[from] simrig::SimError),
}

/// Shorthand for results of this crate.
pub type Result<T, E = DeviceError> = std::result::Result<T, E>;
