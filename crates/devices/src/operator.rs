//! The person at the rig, as calibration needs them: before each capture they set the scene up
//! (hold the board in a new pose, lay it on the plate, take it away). A real rig asks on the
//! terminal ([`TerminalOperator`]); the simulated rig moves its own board (`sim::SimOperator`),
//! so the same calibration loop runs unchanged on both.

use std::io::{BufRead, Write};

use geometry::{Board, BoardPose};

use crate::{DeviceError, Result};

/// What to set up before the next capture.
#[derive(Debug, Clone, PartialEq)]
pub enum Setup {
    /// Hold `board` in front of the projector, pose `index` of `total`: wholly in the camera's
    /// view and lit by the projector, tilted differently from the last pose.
    Board {
        /// This pose (from 0).
        index: usize,
        /// Poses in all.
        total: usize,
        /// The board.
        board: Board,
    },
    /// Lay `board` flat on the plate, printed side up, at `pose` (its first inner corner at
    /// `pose.origin`, rows along the plate's x axis), room lights on.
    PlateAnchor {
        /// The board.
        board: Board,
        /// Where it lies.
        pose: BoardPose,
    },
    /// Take the board away: the camera sees the proxy alone.
    Proxy,
}

impl std::fmt::Display for Setup {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Setup::Board { index, total, board } => write!(
                f,
                "hold the {}x{} board ({} mm squares) in front of the proxy, pose {} of {}: wholly in the camera's view and in the projector's light, tilted 15 to 40 deg, differently each time",
                board.cols,
                board.rows,
                board.square_mm,
                index + 1,
                total
            ),
            Setup::PlateAnchor { board, pose } => write!(
                f,
                "lay the {}x{} board flat on the plate, printed side up, its first inner corner at ({:.0}, {:.0}) mm from the plate's centre, rows along the plate's x edge; lights on",
                board.cols, board.rows, pose.origin.x, pose.origin.y
            ),
            Setup::Proxy => write!(f, "take the board away: the camera sees the proxy alone"),
        }
    }
}

/// Sets the scene up before each capture.
pub trait Operator: Send {
    /// Who does it (for logs).
    fn describe(&self) -> String;
    /// Set `setup` up; returns when it is ready.
    fn prepare(&mut self, setup: &Setup) -> Result<()>;
}

/// A person at the terminal: each setup is printed on stderr, and a line on stdin (Enter) says
/// it is ready. End of input is an error (no one is there to move the board).
pub struct TerminalOperator;

impl Operator for TerminalOperator {
    fn describe(&self) -> String {
        "the person at the terminal".into()
    }
    fn prepare(&mut self, setup: &Setup) -> Result<()> {
        let mut err = std::io::stderr();
        let _ = writeln!(err, "\n>> {setup}\n   then press Enter.");
        let mut line = String::new();
        match std::io::stdin().lock().read_line(&mut line) {
            Ok(0) => Err(DeviceError::Gone {
                device: "operator".into(),
                reason: "standard input closed while waiting for the board".into(),
                fix: "run calibrate at a terminal, or calibrate saved captures with `shadowless calibrate procam`"
                    .into(),
            }),
            Ok(_) => Ok(()),
            Err(e) => {
                Err(DeviceError::Io { path: "<stdin>".into(), action: "reading the operator's answer", source: e })
            }
        }
    }
}
