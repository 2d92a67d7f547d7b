//! Tags-only set-associative caches with LRU replacement (DESIGN §6), the twin of
//! `shaders/cache.wgsl`: each set keeps its tags most recent first; a tag is the block address
//! plus one, so zero is an empty way. Each way also holds the round its block arrives in, which
//! the emulated unit's ray accumulation buffers wait for (`golden::unit`); others leave it 0.

/// Size, associativity and block size of one cache.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct CacheConfig {
    pub size_bytes: u32,
    pub ways: u32,
    pub block_bytes: u32,
}

impl CacheConfig {
    /// The paper's TRV L1 (§4.2): 16 KB, 2-way, 64 B blocks, one per TRV unit.
    pub const TRV_L1: CacheConfig = CacheConfig { size_bytes: 16 << 10, ways: 2, block_bytes: 64 };
    /// The paper's TRV L2: 512 KB, 4-way, 64 B blocks, 8 banks, one per T&I unit.
    pub const TRV_L2: CacheConfig = CacheConfig { size_bytes: 512 << 10, ways: 4, block_bytes: 64 };
    /// The paper's IST L1: 128 KB, 2-way, 64 B blocks.
    pub const IST_L1: CacheConfig = CacheConfig { size_bytes: 128 << 10, ways: 2, block_bytes: 64 };

    pub fn sets(&self) -> u32 {
        (self.size_bytes / (self.ways * self.block_bytes)).max(1)
    }

    /// Words of tag state.
    pub fn tag_words(&self) -> u32 {
        self.sets() * self.ways
    }

    /// Checks that the hardware can be built: power-of-two block size of at least 32 B (so a
    /// 64 B fetch spans at most two blocks), at least one way and one set.
    pub fn validate(&self, what: &str) -> Result<(), String> {
        if !self.block_bytes.is_power_of_two() || self.block_bytes < 32 {
            return Err(format!("{what}: block size {} B must be a power of two of at least 32", self.block_bytes));
        }
        if self.ways == 0 || self.ways > 16 || self.size_bytes < self.ways * self.block_bytes {
            return Err(format!(
                "{what}: {} B in {}-way sets of {} B blocks is not a cache",
                self.size_bytes, self.ways, self.block_bytes
            ));
        }
        Ok(())
    }
}

/// The tag state of one cache.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Cache {
    pub sets: u32,
    pub ways: u32,
    pub tags: Vec<u32>,
    /// Per way, the round its block arrives in; moves with its tag.
    pub ready: Vec<u32>,
}

impl Cache {
    pub fn new(c: &CacheConfig) -> Self {
        let words = c.tag_words() as usize;
        Cache { sets: c.sets(), ways: c.ways, tags: vec![0; words], ready: vec![0; words] }
    }

    /// Looks `block` up and makes it the most recent of its set. True on a hit. A miss's way
    /// arrives in round 0 until [`Cache::ready_mut`] says otherwise.
    pub fn access(&mut self, block: u32) -> bool {
        let s = ((block % self.sets) * self.ways) as usize;
        let tag = block + 1;
        let ways = s..s + self.ways as usize;
        let set = &mut self.tags[ways.clone()];
        let (found, hit) = match set.iter().position(|&t| t == tag) {
            Some(w) => (w, true),
            None => (set.len() - 1, false),
        };
        set.copy_within(0..found, 1);
        set[0] = tag;
        let ready = &mut self.ready[ways];
        let r = if hit { ready[found] } else { 0 };
        ready.copy_within(0..found, 1);
        ready[0] = r;
        hit
    }

    /// The arrival round of the most recent way of `block`'s set: `block`'s own right after
    /// [`Cache::access`].
    pub fn ready_mut(&mut self, block: u32) -> &mut u32 {
        &mut self.ready[((block % self.sets) * self.ways) as usize]
    }

    /// `block`'s arrival round if the cache holds it, without touching the LRU order.
    pub fn peek(&self, block: u32) -> Option<u32> {
        let s = ((block % self.sets) * self.ways) as usize;
        let w = self.tags[s..s + self.ways as usize].iter().position(|&t| t == block + 1)?;
        Some(self.ready[s + w])
    }

    /// The set a block maps to (banks are sets modulo the bank count).
    pub fn set_of(&self, block: u32) -> u32 {
        block % self.sets
    }
}

/// Hits and misses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct CacheStats {
    pub hits: u64,
    pub misses: u64,
}

impl CacheStats {
    pub fn add(&mut self, o: &CacheStats) {
        self.hits += o.hits;
        self.misses += o.misses;
    }

    pub fn record(&mut self, hit: bool) {
        if hit {
            self.hits += 1;
        } else {
            self.misses += 1;
        }
    }

    pub fn accesses(&self) -> u64 {
        self.hits + self.misses
    }

    /// Hit rate in [0, 1]; 0 without accesses.
    pub fn hit_rate(&self) -> f64 {
        if self.accesses() == 0 {
            0.0
        } else {
            self.hits as f64 / self.accesses() as f64
        }
    }
}
