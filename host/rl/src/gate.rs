//! A switch that turns on once a run has learned its task: the share of
//! successful episodes among the last `window` reaches a threshold, and the
//! switch stays on from then ([`crate::SacConfig::residual_argmax_after_success`]).

use std::collections::VecDeque;

/// The success of the last `window` episodes and whether the threshold has
/// been reached.
#[derive(Debug, Clone, PartialEq)]
pub struct SuccessGate {
    threshold: f64,
    window: usize,
    outcomes: VecDeque<bool>,
    successes: usize,
    on: bool,
}

impl SuccessGate {
    /// A gate that opens when `threshold` of the last `window` episodes
    /// succeeded; `threshold` 0 is open from the start.
    pub fn new(threshold: f64, window: usize) -> Self {
        SuccessGate {
            threshold,
            window: window.max(1),
            outcomes: VecDeque::with_capacity(window.max(1)),
            successes: 0,
            on: threshold <= 0.0,
        }
    }

    /// Records the end of an episode; `success` is whether it succeeded.
    /// Before `window` episodes have ended the gate stays shut.
    pub fn record(&mut self, success: bool) {
        if self.on {
            return;
        }
        self.outcomes.push_back(success);
        self.successes += success as usize;
        if self.outcomes.len() > self.window
            && let Some(old) = self.outcomes.pop_front()
        {
            self.successes -= old as usize;
        }
        if self.outcomes.len() == self.window && self.success_rate() >= self.threshold {
            self.on = true;
            self.outcomes.clear();
            self.successes = 0;
        }
    }

    /// Whether the gate has opened.
    pub fn is_on(&self) -> bool {
        self.on
    }

    /// The share of successes among the episodes counted so far (0 when
    /// none; not counted once the gate is open).
    pub fn success_rate(&self) -> f64 {
        if self.outcomes.is_empty() {
            0.0
        } else {
            self.successes as f64 / self.outcomes.len() as f64
        }
    }

    /// The state a checkpoint keeps: the outcomes counted, oldest first, as
    /// a string of `1` (success) and `0`, and whether the gate is open.
    pub fn to_saved(&self) -> (String, bool) {
        let s = self
            .outcomes
            .iter()
            .map(|&o| if o { '1' } else { '0' })
            .collect();
        (s, self.on)
    }

    /// Restores [`SuccessGate::to_saved`]'s state; refuses a string with
    /// other characters than `0` and `1` or longer than the window.
    pub fn restore(&mut self, outcomes: &str, on: bool) -> Result<(), String> {
        if outcomes.len() > self.window {
            return Err(format!(
                "the success gate's saved outcomes count {} episodes, more than its window of {}",
                outcomes.len(),
                self.window
            ));
        }
        let mut q = VecDeque::with_capacity(self.window);
        for c in outcomes.chars() {
            match c {
                '1' => q.push_back(true),
                '0' => q.push_back(false),
                _ => {
                    return Err(format!(
                        "the success gate's saved outcomes must be 0s and 1s, found {c:?}"
                    ));
                }
            }
        }
        self.successes = q.iter().filter(|&&o| o).count();
        self.outcomes = q;
        self.on = on || self.threshold <= 0.0;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn opens_when_the_window_reaches_the_threshold_and_stays_open() {
        let mut g = SuccessGate::new(0.75, 4);
        for s in [true, true, true] {
            g.record(s);
            assert!(!g.is_on(), "fewer episodes than the window keep it shut");
        }
        g.record(false);
        assert!(g.is_on(), "3 of 4 reach 0.75");
        g.record(false);
        g.record(false);
        assert!(g.is_on(), "once open it stays open");
    }

    #[test]
    fn old_episodes_leave_the_window() {
        let mut g = SuccessGate::new(1.0, 3);
        for s in [false, true, true] {
            g.record(s);
        }
        assert!(!g.is_on());
        assert!((g.success_rate() - 2.0 / 3.0).abs() < 1e-12);
        g.record(true);
        assert!(g.is_on(), "the early failure has left the window");
    }

    #[test]
    fn zero_threshold_is_open_from_the_start() {
        assert!(SuccessGate::new(0.0, 100).is_on());
    }

    #[test]
    fn saved_state_round_trips_and_bad_state_is_refused() {
        let mut g = SuccessGate::new(0.9, 5);
        for s in [true, false, true] {
            g.record(s);
        }
        let (s, on) = g.to_saved();
        assert_eq!((s.as_str(), on), ("101", false));
        let mut back = SuccessGate::new(0.9, 5);
        back.restore(&s, on).unwrap();
        assert_eq!(back, g);
        assert!(back.restore("10x", false).is_err());
        assert!(back.restore("111111", false).is_err());
    }
}
