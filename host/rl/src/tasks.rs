//! Small native continuous-control tasks that show the learner learns,
//! before it meets the robot: a 2-D point reach (quick enough for a test)
//! and gymnasium's `Pendulum-v1` (for a learning curve to set beside SB3's).

use crate::error::RlError;
use crate::sac::Sac;
use crate::{PolicyKind, SacConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A vector environment with actions in `[-1, 1]^d`.
pub trait VecEnv {
    /// Observation dimension.
    fn obs_dim(&self) -> usize;
    /// Action dimension.
    fn action_dim(&self) -> usize;
    /// Starts an episode.
    fn reset(&mut self, rng: &mut ChaCha8Rng) -> Vec<f32>;
    /// Applies an action: next observation, reward, terminated, truncated.
    fn step(&mut self, action: &[f32]) -> (Vec<f32>, f32, bool, bool);
}

/// 2-D point reach: a point in `[-1, 1]²` moves by `0.1 · a` per step towards
/// a random goal; reward `−|goal − pos|`; 20 steps; observation
/// `(pos, goal − pos)`. Random actions return about −16, a good policy about −4.
#[derive(Debug, Clone, Default)]
pub struct PointReach {
    pos: [f32; 2],
    goal: [f32; 2],
    t: u32,
}

impl PointReach {
    /// Episode length.
    pub const STEPS: u32 = 20;
    /// Distance under which the goal counts as reached.
    pub const SUCCESS_DIST: f32 = 0.1;

    /// Distance of the point from the goal.
    pub fn distance(&self) -> f32 {
        ((self.goal[0] - self.pos[0]).powi(2) + (self.goal[1] - self.pos[1]).powi(2)).sqrt()
    }

    fn obs(&self) -> Vec<f32> {
        vec![
            self.pos[0],
            self.pos[1],
            self.goal[0] - self.pos[0],
            self.goal[1] - self.pos[1],
        ]
    }
}

impl VecEnv for PointReach {
    fn obs_dim(&self) -> usize {
        4
    }
    fn action_dim(&self) -> usize {
        2
    }
    fn reset(&mut self, rng: &mut ChaCha8Rng) -> Vec<f32> {
        self.pos = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
        self.goal = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
        self.t = 0;
        self.obs()
    }
    fn step(&mut self, a: &[f32]) -> (Vec<f32>, f32, bool, bool) {
        for (p, a) in self.pos.iter_mut().zip(a) {
            *p = (*p + 0.1 * a.clamp(-1.0, 1.0)).clamp(-1.0, 1.0);
        }
        self.t += 1;
        (self.obs(), -self.distance(), false, self.t >= Self::STEPS)
    }
}

/// gymnasium's `Pendulum-v1`, same dynamics and reward: `θ̈ = 3g/(2l)·sin θ +
/// 3/(ml²)·u`, `dt = 0.05`, `|θ̇| ≤ 8`, torque `u = 2a ∈ [-2, 2]`, reward
/// `−(θ² + 0.1θ̇² + 0.001u²)` (θ normalised to `[−π, π)`), 200 steps,
/// start `θ ~ U(−π, π)`, `θ̇ ~ U(−1, 1)`; observation `(cos θ, sin θ, θ̇)`.
#[derive(Debug, Clone, Default)]
pub struct Pendulum {
    th: f64,
    thdot: f64,
    t: u32,
}

impl Pendulum {
    /// Episode length (gymnasium's TimeLimit).
    pub const STEPS: u32 = 200;

    fn obs(&self) -> Vec<f32> {
        vec![
            self.th.cos() as f32,
            self.th.sin() as f32,
            self.thdot as f32,
        ]
    }
}

impl VecEnv for Pendulum {
    fn obs_dim(&self) -> usize {
        3
    }
    fn action_dim(&self) -> usize {
        1
    }
    fn reset(&mut self, rng: &mut ChaCha8Rng) -> Vec<f32> {
        self.th = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        self.thdot = rng.random_range(-1.0..1.0);
        self.t = 0;
        self.obs()
    }
    fn step(&mut self, a: &[f32]) -> (Vec<f32>, f32, bool, bool) {
        let (g, m, l, dt) = (10.0, 1.0, 1.0, 0.05);
        let u = 2.0 * f64::from(a[0]).clamp(-1.0, 1.0);
        let pi = std::f64::consts::PI;
        let norm = (self.th + pi).rem_euclid(2.0 * pi) - pi;
        let cost = norm * norm + 0.1 * self.thdot * self.thdot + 0.001 * u * u;
        let thdot = (self.thdot
            + (3.0 * g / (2.0 * l) * self.th.sin() + 3.0 / (m * l * l) * u) * dt)
            .clamp(-8.0, 8.0);
        self.th += thdot * dt;
        self.thdot = thdot;
        self.t += 1;
        (self.obs(), -cost as f32, false, self.t >= Self::STEPS)
    }
}

/// Mean return of `episodes` deterministic episodes from fixed seeds.
pub fn evaluate(
    sac: &mut Sac,
    env: &mut dyn VecEnv,
    episodes: usize,
    seed: u64,
) -> Result<f64, RlError> {
    let mut total = 0.0;
    for e in 0..episodes {
        let mut rng = ChaCha8Rng::seed_from_u64(seed + e as u64);
        let mut o = env.reset(&mut rng);
        loop {
            let a = sac.act_vector(&o, true)?;
            let (n, r, term, trunc) = env.step(&a);
            total += f64::from(r);
            o = n;
            if term || trunc {
                break;
            }
        }
    }
    Ok(total / episodes as f64)
}

/// Trains on `env` for `steps` environment steps (one `maybe_train` per
/// step, SB3's schedule) and returns `(step, mean evaluation return)` every
/// `eval_every` steps.
pub fn train(
    sac: &mut Sac,
    env: &mut dyn VecEnv,
    steps: usize,
    eval_every: usize,
    seed: u64,
) -> Result<Vec<(usize, f64)>, RlError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let eval_env_seed = 10_000;
    let mut curve = Vec::new();
    let mut o = env.reset(&mut rng);
    for s in 1..=steps {
        let a = sac.act_vector(&o, false)?;
        let (n, r, term, trunc) = env.step(&a);
        sac.observe_vector(&o, &a, r, &n, term)?;
        o = if term || trunc {
            env.reset(&mut rng)
        } else {
            n
        };
        sac.maybe_train()?;
        if eval_every > 0 && s % eval_every == 0 {
            // Evaluation uses its own environment state; the training episode goes on.
            let mut probe = EnvBox::like(env);
            curve.push((s, evaluate(sac, probe.as_mut(), 5, eval_env_seed)?));
        }
    }
    Ok(curve)
}

/// A fresh environment of the same kind, for evaluation.
struct EnvBox;

impl EnvBox {
    fn like(env: &dyn VecEnv) -> Box<dyn VecEnv> {
        match (env.obs_dim(), env.action_dim()) {
            (4, 2) => Box::new(PointReach::default()),
            _ => Box::new(Pendulum::default()),
        }
    }
}

/// The SAC settings of the point-reach check: SB3 defaults except a small
/// MLP, a short horizon and a short warm-up, so it solves in seconds.
pub fn point_reach_config() -> SacConfig {
    SacConfig {
        policy: PolicyKind::Mlp { obs_dim: 4 },
        action_dim: 2,
        learning_rate: 1e-3,
        buffer_size: 10_000,
        learning_starts: 200,
        batch_size: 64,
        gamma: 0.9,
        net_arch: vec![64, 64],
        ..SacConfig::default()
    }
}

/// The SAC settings of the pendulum curve: RL Zoo's SAC `Pendulum-v1`
/// hyperparameters (SB3 defaults with learning rate 1e-3, γ 0.99, [256, 256]).
pub fn pendulum_config() -> SacConfig {
    SacConfig {
        policy: PolicyKind::Mlp { obs_dim: 3 },
        action_dim: 1,
        learning_rate: 1e-3,
        buffer_size: 1_000_000,
        learning_starts: 100,
        gamma: 0.99,
        ..SacConfig::default()
    }
}
