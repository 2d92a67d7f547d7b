//! The T&I units' memory channels in the cycle-level simulation: each channel moves one block
//! at a time, first come, first served, in `block_bytes / (channel bytes per cycle)` cycles, and
//! the block arrives `latency` cycles after its transfer ends. Blocks are interleaved over the
//! channels by address (block number modulo the channel count).
//!
//! [`Channels::shared`] is the hardware: every unit's requests on the same channels, which ties
//! the units together cycle by cycle. [`Channels::split`] gives each unit its share of the
//! bandwidth as one channel of its own, so that the units can run on parallel threads; its
//! error against the shared channels is measured (`docs/results.md`).

/// The channels one simulation's requests go to.
#[derive(Clone, Debug)]
pub struct Channels {
    /// Per channel, the cycle (fractional when a unit's share of the bandwidth is) from which
    /// it is free.
    free: Vec<f64>,
    /// Cycles one channel takes to move a block.
    block_cycles: f64,
    latency: u64,
    /// Blocks moved, and the cycles requests waited for a busy channel.
    pub blocks: u64,
    pub queue_cycles: f64,
}

impl Channels {
    /// `channels` channels of `bytes_per_cycle` each, shared by every unit.
    pub fn shared(channels: u32, bytes_per_cycle: f64, block_bytes: u32, latency: u64) -> Channels {
        Channels {
            free: vec![0.0; channels.max(1) as usize],
            block_cycles: block_bytes as f64 / bytes_per_cycle,
            latency,
            blocks: 0,
            queue_cycles: 0.0,
        }
    }

    /// One unit's share of `channels` channels split evenly over `units` units: one channel of
    /// `channels / units` of the bandwidth.
    pub fn split(channels: u32, units: u32, bytes_per_cycle: f64, block_bytes: u32, latency: u64) -> Channels {
        let share = channels.max(1) as f64 / units.max(1) as f64;
        Channels::shared(1, bytes_per_cycle * share, block_bytes, latency)
    }

    /// A request for `block` made in cycle `t`: the cycle its data arrives.
    pub fn request(&mut self, t: u64, block: u32) -> u64 {
        let c = block as usize % self.free.len();
        let start = self.free[c].max(t as f64);
        self.queue_cycles += start - t as f64;
        self.free[c] = start + self.block_cycles;
        self.blocks += 1;
        (start + self.block_cycles).ceil() as u64 + self.latency
    }
}

#[cfg(test)]
mod tests {
    use super::Channels;

    /// 16 B a cycle moves a 64 B block in 4 cycles; a second block on the same channel waits
    /// for the first, one on the other channel does not.
    #[test]
    fn a_channel_moves_one_block_at_a_time() {
        let mut c = Channels::shared(2, 16.0, 64, 50);
        assert_eq!(c.request(10, 0), 10 + 4 + 50);
        assert_eq!(c.request(10, 2), 10 + 8 + 50);
        assert_eq!(c.request(11, 1), 11 + 4 + 50);
        assert_eq!((c.blocks, c.queue_cycles), (3, 4.0));
        // Three units' share of two channels: 64 B at 16 · 2/3 B a cycle, 6 cycles.
        let mut s = Channels::split(2, 3, 16.0, 64, 0);
        assert_eq!(s.request(0, 7), 6);
        assert_eq!(s.request(0, 8), 12);
    }
}
