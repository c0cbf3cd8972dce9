//! A compact replay buffer.
//!
//! Observations live in their own ring, crops quantised to u8 (the depth
//! channel, height / 0.15 m in `[0, 1]`, keeps 0.6 mm steps), and each
//! transition names its observation and next observation by id. When a
//! transition's observation is the previous transition's next observation
//! (the same episode going on), it is not stored again: a run of `L`-step
//! episodes stores `L + 1` observations per `L` transitions.
//!
//! Sampling is uniform with replacement (SB3's `ReplayBuffer.sample`) from a
//! seeded generator the caller passes in.

use crate::error::RlError;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Sizes of one stored observation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ObsLayout {
    /// Bytes of u8 crops (0 for vector observations).
    pub crop_bytes: usize,
    /// Number of f32 values besides the crops.
    pub floats: usize,
}

impl ObsLayout {
    /// Bytes one stored observation takes.
    pub fn bytes(&self) -> usize {
        self.crop_bytes + 4 * self.floats
    }
}

/// One observation in stored form.
#[derive(Debug, Clone, PartialEq)]
pub struct ObsRecord {
    /// Quantised crops.
    pub crops: Vec<u8>,
    /// Other values.
    pub floats: Vec<f32>,
}

/// A sampled minibatch, observations still in stored form.
#[derive(Debug, Clone)]
pub struct Sample {
    /// Rows.
    pub n: usize,
    /// Crops of the observations, row after row.
    pub obs_crops: Vec<u8>,
    /// Floats of the observations, row after row.
    pub obs_floats: Vec<f32>,
    /// Crops of the next observations.
    pub next_crops: Vec<u8>,
    /// Floats of the next observations.
    pub next_floats: Vec<f32>,
    /// Actions, `n × action_dim`.
    pub actions: Vec<f32>,
    /// Rewards.
    pub rewards: Vec<f32>,
    /// 1 where the episode terminated (no bootstrapping), else 0.
    pub dones: Vec<f32>,
}

/// The replay buffer.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayBuffer {
    layout: ObsLayout,
    action_dim: usize,
    capacity: usize,
    obs_capacity: usize,
    obs_crops: Vec<u8>,
    obs_floats: Vec<f32>,
    /// Observations ever written; the next gets this id.
    obs_count: u64,
    t_obs: Vec<u64>,
    t_next: Vec<u64>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    dones: Vec<f32>,
    /// Ring index of the oldest transition.
    t_start: usize,
    t_len: usize,
    last_next: Option<u64>,
}

/// The raw contents of a buffer, as checkpoints store them.
#[derive(Debug, Clone, PartialEq)]
pub struct BufferParts {
    /// Observation ring of crops.
    pub obs_crops: Vec<u8>,
    /// Observation ring of floats.
    pub obs_floats: Vec<f32>,
    /// Observation ids of the transition ring.
    pub t_obs: Vec<u64>,
    /// Next-observation ids of the transition ring.
    pub t_next: Vec<u64>,
    /// Actions of the transition ring.
    pub actions: Vec<f32>,
    /// Rewards of the transition ring.
    pub rewards: Vec<f32>,
    /// Done flags of the transition ring.
    pub dones: Vec<f32>,
    /// `[obs_count, t_start, t_len, last_next + 1 (0 = none)]`.
    pub counters: [u64; 4],
}

impl ReplayBuffer {
    /// A buffer for `capacity` transitions. The observation ring holds
    /// `capacity + capacity / 10 + 1` observations, enough for the
    /// paper's 10-step episodes; memory grows as it fills.
    pub fn new(layout: ObsLayout, action_dim: usize, capacity: usize) -> Self {
        ReplayBuffer {
            layout,
            action_dim,
            capacity,
            obs_capacity: capacity + capacity / 10 + 1,
            obs_crops: Vec::new(),
            obs_floats: Vec::new(),
            obs_count: 0,
            t_obs: Vec::new(),
            t_next: Vec::new(),
            actions: Vec::new(),
            rewards: Vec::new(),
            dones: Vec::new(),
            t_start: 0,
            t_len: 0,
            last_next: None,
        }
    }

    /// Transitions stored.
    pub fn len(&self) -> usize {
        self.t_len
    }

    /// True when nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.t_len == 0
    }

    /// Forgets every observation and transition (and frees their memory);
    /// layout, action size and capacity stay.
    pub fn clear(&mut self) {
        *self = ReplayBuffer::new(self.layout, self.action_dim, self.capacity);
    }

    /// The observation layout.
    pub fn layout(&self) -> ObsLayout {
        self.layout
    }

    /// Observations stored now.
    pub fn stored_observations(&self) -> usize {
        (self.obs_count as usize).min(self.obs_capacity)
    }

    /// Bytes held by stored observations and transitions.
    pub fn bytes_used(&self) -> usize {
        self.stored_observations() * self.layout.bytes()
            + self.t_len * (16 + 4 * (self.action_dim + 2))
    }

    fn obs_live(&self, id: u64) -> bool {
        id < self.obs_count && self.obs_count - id <= self.obs_capacity as u64
    }

    fn obs_slot(&self, id: u64) -> usize {
        (id % self.obs_capacity as u64) as usize
    }

    fn obs_equals(&self, id: u64, rec: &ObsRecord) -> bool {
        let s = self.obs_slot(id);
        let l = self.layout;
        self.obs_crops[s * l.crop_bytes..(s + 1) * l.crop_bytes] == rec.crops[..]
            && self.obs_floats[s * l.floats..(s + 1) * l.floats] == rec.floats[..]
    }

    fn push_obs(&mut self, rec: &ObsRecord) -> u64 {
        let id = self.obs_count;
        // Transitions that name the observation about to be overwritten go first.
        if id >= self.obs_capacity as u64 {
            let dying = id - self.obs_capacity as u64;
            while self.t_len > 0 && self.t_obs[self.t_start] <= dying {
                self.t_start = (self.t_start + 1) % self.capacity;
                self.t_len -= 1;
            }
        }
        let l = self.layout;
        let s = self.obs_slot(id);
        if s * l.crop_bytes == self.obs_crops.len() && s * l.floats == self.obs_floats.len() {
            self.obs_crops.extend_from_slice(&rec.crops);
            self.obs_floats.extend_from_slice(&rec.floats);
        } else {
            self.obs_crops[s * l.crop_bytes..(s + 1) * l.crop_bytes].copy_from_slice(&rec.crops);
            self.obs_floats[s * l.floats..(s + 1) * l.floats].copy_from_slice(&rec.floats);
        }
        self.obs_count += 1;
        id
    }

    /// Stores one transition; `done` means terminated (no bootstrapping).
    pub fn push(
        &mut self,
        obs: &ObsRecord,
        action: &[f32],
        reward: f32,
        next: &ObsRecord,
        done: bool,
    ) -> Result<(), RlError> {
        let l = self.layout;
        for (what, r) in [("observation", obs), ("next observation", next)] {
            if r.crops.len() != l.crop_bytes || r.floats.len() != l.floats {
                return Err(RlError::Input(format!(
                    "{what} has {} crop bytes and {} values, the buffer stores {} and {}",
                    r.crops.len(),
                    r.floats.len(),
                    l.crop_bytes,
                    l.floats
                )));
            }
        }
        if action.len() != self.action_dim {
            return Err(RlError::Input(format!(
                "action has {} values, expected {}",
                action.len(),
                self.action_dim
            )));
        }
        let obs_id = match self.last_next {
            Some(id) if self.obs_live(id) && self.obs_equals(id, obs) => id,
            _ => self.push_obs(obs),
        };
        let next_id = self.push_obs(next);
        if !self.obs_live(obs_id) {
            // Only possible with a one-slot observation ring.
            return Err(RlError::Input(
                "replay buffer too small to hold one transition".into(),
            ));
        }
        if self.t_len == self.capacity {
            self.t_start = (self.t_start + 1) % self.capacity;
            self.t_len -= 1;
        }
        let slot = (self.t_start + self.t_len) % self.capacity;
        let a = self.action_dim;
        if slot == self.t_obs.len() {
            self.t_obs.push(obs_id);
            self.t_next.push(next_id);
            self.actions.extend_from_slice(action);
            self.rewards.push(reward);
            self.dones.push(if done { 1.0 } else { 0.0 });
        } else {
            self.t_obs[slot] = obs_id;
            self.t_next[slot] = next_id;
            self.actions[slot * a..(slot + 1) * a].copy_from_slice(action);
            self.rewards[slot] = reward;
            self.dones[slot] = if done { 1.0 } else { 0.0 };
        }
        self.t_len += 1;
        self.last_next = Some(next_id);
        Ok(())
    }

    /// Samples `n` transitions uniformly with replacement.
    pub fn sample(&self, n: usize, rng: &mut ChaCha8Rng) -> Result<Sample, RlError> {
        if self.t_len == 0 {
            return Err(RlError::Input(
                "cannot sample from an empty replay buffer".into(),
            ));
        }
        let l = self.layout;
        let a = self.action_dim;
        let mut s = Sample {
            n,
            obs_crops: Vec::with_capacity(n * l.crop_bytes),
            obs_floats: Vec::with_capacity(n * l.floats),
            next_crops: Vec::with_capacity(n * l.crop_bytes),
            next_floats: Vec::with_capacity(n * l.floats),
            actions: Vec::with_capacity(n * a),
            rewards: Vec::with_capacity(n),
            dones: Vec::with_capacity(n),
        };
        for _ in 0..n {
            let i = rng.random_range(0..self.t_len);
            let t = (self.t_start + i) % self.capacity;
            for (id, crops, floats) in [
                (self.t_obs[t], &mut s.obs_crops, &mut s.obs_floats),
                (self.t_next[t], &mut s.next_crops, &mut s.next_floats),
            ] {
                let o = self.obs_slot(id);
                crops.extend_from_slice(&self.obs_crops[o * l.crop_bytes..(o + 1) * l.crop_bytes]);
                floats.extend_from_slice(&self.obs_floats[o * l.floats..(o + 1) * l.floats]);
            }
            s.actions
                .extend_from_slice(&self.actions[t * a..(t + 1) * a]);
            s.rewards.push(self.rewards[t]);
            s.dones.push(self.dones[t]);
        }
        Ok(s)
    }

    /// The raw contents, for checkpoints.
    pub fn to_parts(&self) -> BufferParts {
        BufferParts {
            obs_crops: self.obs_crops.clone(),
            obs_floats: self.obs_floats.clone(),
            t_obs: self.t_obs.clone(),
            t_next: self.t_next.clone(),
            actions: self.actions.clone(),
            rewards: self.rewards.clone(),
            dones: self.dones.clone(),
            counters: [
                self.obs_count,
                self.t_start as u64,
                self.t_len as u64,
                self.last_next.map_or(0, |v| v + 1),
            ],
        }
    }

    /// Restores contents written by [`ReplayBuffer::to_parts`] into a buffer
    /// of the same layout and capacity; says what does not fit.
    pub fn restore(&mut self, p: BufferParts) -> Result<(), RlError> {
        let l = self.layout;
        let stored_obs = p
            .obs_crops
            .len()
            .checked_div(l.crop_bytes)
            .unwrap_or(p.obs_floats.len() / l.floats.max(1));
        let tr = p.t_obs.len();
        let ok = stored_obs <= self.obs_capacity
            && p.obs_crops.len() == stored_obs * l.crop_bytes
            && p.obs_floats.len() == stored_obs * l.floats
            && tr <= self.capacity
            && p.t_next.len() == tr
            && p.actions.len() == tr * self.action_dim
            && p.rewards.len() == tr
            && p.dones.len() == tr
            && p.counters[2] as usize <= tr
            && (p.counters[1] as usize) < tr.max(1)
            && stored_obs == (p.counters[0] as usize).min(self.obs_capacity);
        if !ok {
            return Err(RlError::Checkpoint(format!(
                "replay buffer contents do not fit this buffer ({} observations of {} bytes, {} transitions, capacity {}): was the checkpoint written with another buffer_size or policy?",
                stored_obs,
                l.bytes(),
                tr,
                self.capacity
            )));
        }
        self.obs_crops = p.obs_crops;
        self.obs_floats = p.obs_floats;
        self.t_obs = p.t_obs;
        self.t_next = p.t_next;
        self.actions = p.actions;
        self.rewards = p.rewards;
        self.dones = p.dones;
        self.obs_count = p.counters[0];
        self.t_start = p.counters[1] as usize;
        self.t_len = p.counters[2] as usize;
        self.last_next = p.counters[3].checked_sub(1);
        Ok(())
    }
}
