//! TUIO 1.1 output: `/tuio/2Dcur` bundles (source, alive, set, fseq) over UDP, by default to
//! 127.0.0.1:3333, with coordinates normalised to `[0, 1]` over the camera frame (x right, y
//! down), velocities in frame widths and heights per second.
//!
//! One extra message per touch carries what TUIO has no field for, in the same bundle before
//! `fseq`: `/shadowless/touch ,ifffs <session id> <x mm> <y mm> <z mm> <segment>`. It holds
//! the surface point in millimetres (the plate frame, or the plane's own 2-D coordinates under a
//! homography) and the segment's name (empty when unknown). TUIO clients ignore addresses they
//! do not know.

use std::net::UdpSocket;

use glam::{DVec2, DVec3};
use rosc::{OscBundle, OscMessage, OscPacket, OscTime, OscType};

use crate::{Result, TouchError};

/// One touch as TUIO sends it.
#[derive(Debug, Clone, PartialEq)]
pub struct TuioTouch<'a> {
    /// Session id.
    pub id: u32,
    /// Position, normalised to `[0, 1]`.
    pub position: DVec2,
    /// Velocity, normalised per second.
    pub velocity: DVec2,
    /// Surface point (mm), when known.
    pub surface_mm: Option<DVec3>,
    /// Segment name, when known.
    pub segment: Option<&'a str>,
}

fn msg(addr: &str, args: Vec<OscType>) -> OscPacket {
    OscPacket::Message(OscMessage { addr: addr.into(), args })
}

/// The bundle of frame `fseq` with these touches (all of them alive).
pub fn tuio_bundle(fseq: i32, touches: &[TuioTouch<'_>]) -> OscPacket {
    let mut content =
        vec![msg("/tuio/2Dcur", vec![OscType::String("source".into()), OscType::String("shadowless".into())])];
    let mut alive = vec![OscType::String("alive".into())];
    alive.extend(touches.iter().map(|t| OscType::Int(t.id as i32)));
    content.push(msg("/tuio/2Dcur", alive));
    for t in touches {
        content.push(msg(
            "/tuio/2Dcur",
            vec![
                OscType::String("set".into()),
                OscType::Int(t.id as i32),
                OscType::Float(t.position.x as f32),
                OscType::Float(t.position.y as f32),
                OscType::Float(t.velocity.x as f32),
                OscType::Float(t.velocity.y as f32),
                OscType::Float(t.velocity.length() as f32),
            ],
        ));
        let s = t.surface_mm.unwrap_or(DVec3::splat(f64::NAN));
        content.push(msg(
            "/shadowless/touch",
            vec![
                OscType::Int(t.id as i32),
                OscType::Float(s.x as f32),
                OscType::Float(s.y as f32),
                OscType::Float(s.z as f32),
                OscType::String(t.segment.unwrap_or("").into()),
            ],
        ));
    }
    content.push(msg("/tuio/2Dcur", vec![OscType::String("fseq".into()), OscType::Int(fseq)]));
    OscPacket::Bundle(OscBundle { timetag: OscTime { seconds: 0, fractional: 1 }, content })
}

/// Sends TUIO bundles to one UDP address.
pub struct TuioSender {
    socket: UdpSocket,
    address: String,
    fseq: i32,
}

impl TuioSender {
    /// A sender to `address` (`host:port`; TUIO's default is `127.0.0.1:3333`).
    pub fn new(address: &str) -> Result<TuioSender> {
        let err = |reason: &str, source| TouchError::Tuio { address: address.into(), reason: reason.into(), source };
        let socket = UdpSocket::bind("0.0.0.0:0").map_err(|e| err("cannot open a UDP socket", e))?;
        socket.connect(address).map_err(|e| err("cannot reach it (give host:port, e.g. 127.0.0.1:3333)", e))?;
        Ok(TuioSender { socket, address: address.into(), fseq: 0 })
    }

    /// Send one frame's touches.
    pub fn send(&mut self, touches: &[TuioTouch<'_>]) -> Result<()> {
        self.fseq = self.fseq.wrapping_add(1);
        let bytes = rosc::encoder::encode(&tuio_bundle(self.fseq, touches))
            .map_err(|source| TouchError::TuioEncoding { address: self.address.clone(), source })?;
        self.socket.send(&bytes).map_err(|source| TouchError::Tuio {
            address: self.address.clone(),
            reason: "sending".into(),
            source,
        })?;
        Ok(())
    }
}
