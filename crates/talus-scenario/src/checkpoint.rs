//! Run checkpoints: the world's own checkpoint (bit-identical resume) followed by the run
//! loop's state; and reading balls out of any talus checkpoint for a new run's source.

use crate::inputs::BallSet;
use crate::state::RunState;
use talus_core::{Dim, Vector, World};

const RUN_MAGIC: &[u8] = b"TALUSRUN1";

/// Serialises world and run state.
pub fn encode<D: Dim>(w: &World<D>, st: &RunState) -> Vec<u8> {
    let wb = w.to_checkpoint();
    let mut out = RUN_MAGIC.to_vec();
    out.extend_from_slice(&(wb.len() as u64).to_le_bytes());
    out.extend(wb);
    out.extend(bincode::serialize(st).expect("run state serialises"));
    out
}

fn split(bytes: &[u8]) -> Result<(&[u8], Option<&[u8]>), String> {
    if bytes.starts_with(RUN_MAGIC) {
        let h = RUN_MAGIC.len();
        if bytes.len() < h + 8 {
            return Err("truncated run checkpoint".into());
        }
        let n = u64::from_le_bytes(bytes[h..h + 8].try_into().unwrap()) as usize;
        if bytes.len() < h + 8 + n {
            return Err("truncated run checkpoint".into());
        }
        Ok((&bytes[h + 8..h + 8 + n], Some(&bytes[h + 8 + n..])))
    } else {
        Ok((bytes, None))
    }
}

/// World and run state from a run checkpoint.
pub fn decode<D: Dim>(bytes: &[u8]) -> Result<(World<D>, RunState), String> {
    let (wb, sb) = split(bytes)?;
    let sb = sb.ok_or("a settled-state checkpoint, not a run checkpoint")?;
    let w = World::<D>::from_checkpoint(wb)?;
    let st = bincode::deserialize(sb).map_err(|e| format!("corrupt run state: {e}"))?;
    Ok((w, st))
}

/// The balls of any talus checkpoint (settled or run).
pub fn balls_of<D: Dim>(bytes: &[u8]) -> Result<BallSet, String> {
    let (wb, _) = split(bytes)?;
    let w = World::<D>::from_checkpoint(wb)?;
    let b = &w.balls;
    Ok(BallSet {
        pos: b.pos.iter().map(|p| p.to3()).collect(),
        radius: b.radius.clone(),
        vel: b.vel.iter().map(|p| p.to3()).collect(),
        spin: b.spin.iter().map(|p| p.to3()).collect(),
    })
}
