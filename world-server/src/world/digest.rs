//! The state digest: every tick's robot and puck state, bit for bit, folded into one BLAKE3
//! hash that tells two runs apart.

use super::World;

/// Bytes of state gathered before they are hashed (see `World::fold_digest`).
pub(super) const DIGEST_BATCH: usize = 64 * 1024;

impl World {
    /// Folds the tick's state into the digest. The bytes are gathered over ticks and hashed
    /// in batches: the digest of a byte stream does not depend on how it is cut, and BLAKE3
    /// is several times faster on long inputs than on one small tick's.
    pub(super) fn fold_digest(&mut self) {
        let b = &mut self.digest_buf;
        b.extend_from_slice(&self.tick.to_le_bytes());
        for r in &self.robots {
            b.extend_from_slice(&r.pos.x.to_bits().to_le_bytes());
            b.extend_from_slice(&r.pos.y.to_bits().to_le_bytes());
            b.extend_from_slice(&r.heading.to_bits().to_le_bytes());
            b.extend_from_slice(&[r.color as u8, r.online as u8]);
        }
        for p in &self.pucks {
            b.extend_from_slice(&p.id.to_le_bytes());
            b.extend_from_slice(&p.pos.x.to_bits().to_le_bytes());
            b.extend_from_slice(&p.pos.y.to_bits().to_le_bytes());
            b.extend_from_slice(&[p.color as u8]);
        }
        if b.len() >= DIGEST_BATCH {
            self.digest.update(b);
            b.clear();
        }
    }
}
