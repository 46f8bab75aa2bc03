//! Which of a simulation's team sizes runs its next block of steps: a pure
//! policy, fed the blocks' timings, with no thread of its own.

/// Which of a simulation's team sizes runs its next block of steps. A second
/// thread pays only if its core is really free: on a shared machine it can
/// halve the speed for minutes (measured here: two threads at 100 µs/step
/// against one at 55). So the team times its blocks in each size, keeps to the
/// faster, and tries the other for two blocks (timing the second) after `RETRY`
/// blocks, then after twice as many each time the try changes nothing, up to
/// `MAX_RETRY`: on a quiet machine the tries cost little, and a size that
/// slows down is left once its last `RECENT` blocks all show it. The pieces
/// are the same either way, and so are the bits.
///
/// A size is judged by its best recent block, not by a mean: noise on a shared
/// machine only ever slows a block, and it slows a block of two members more
/// than one of one (either member's pause stalls both at the next barrier).
/// With a mean, one slow block of 25 steps sent the team to one thread until
/// the next try, up to `MAX_RETRY` blocks later, although two were 1.8 times
/// faster.
#[derive(Clone, Copy, Debug, Default)]
pub struct Pace {
    /// Nanoseconds per step of the last timed blocks, alone and with the whole team.
    recent: [Recent; 2],
    blocks: u64,
    /// Members of the last block: the first block after a change of size is not
    /// timed, since it pays for moving the particles between the cores' caches.
    last: usize,
    /// Always the whole team (the benchmark measures what two threads can do).
    pinned: bool,
    /// The block at which the other size is tried next, the blocks between
    /// tries (0: `RETRY`), and whether one thread was the faster when the
    /// current try began.
    next_try: u64,
    interval: u64,
    before_try: Option<bool>,
    /// Steps run with the whole team, and in all.
    pub steps_shared: u64,
    pub steps: u64,
}

impl Pace {
    const RETRY: u64 = 32;
    /// Timed blocks a size is judged by.
    const RECENT: usize = 4;
    const MAX_RETRY: u64 = 1024;
    /// Blocks shorter than this are run with the whole team and not timed.
    const TIMED: u64 = 8;

    /// A pace that always runs the whole team.
    pub fn pinned() -> Pace {
        Pace { pinned: true, ..Pace::default() }
    }

    /// Steps at most in a block that tries a size or times it for the first time:
    /// long enough to time, short enough that a slower size costs little (a run
    /// that observes rarely would otherwise spend whole cycles on one thread).
    const TRY_STEPS: u64 = 250;

    /// Members and steps for the next block of (up to) `steps` on a team of
    /// `size`: the faster size, the other during a try; a try, or a size's first
    /// timing, runs at most `TRY_STEPS` of them.
    pub fn plan(&self, size: usize, steps: u64) -> (usize, u64) {
        if size == 1 || steps < Self::TIMED || self.pinned {
            return (size, steps);
        }
        let trying = self.trying();
        // A try runs the size other than the one faster when it began.
        let alone = if trying {
            !self.before_try.unwrap_or_else(|| self.alone_faster())
        } else {
            self.alone_faster()
        };
        let untimed = self.recent[usize::from(!alone)].best().is_none();
        let members = if alone { 1 } else { size };
        (members, if trying || untimed { steps.min(Self::TRY_STEPS) } else { steps })
    }

    /// Whether one thread's timed blocks are faster (timing both first: the
    /// whole team, then one).
    fn alone_faster(&self) -> bool {
        match [self.recent[0].best(), self.recent[1].best()] {
            [Some(alone), Some(shared)] => alone < shared,
            [_, shared] => shared.is_some(),
        }
    }

    /// Whether the next block belongs to a try of the other size.
    fn trying(&self) -> bool {
        let next = if self.interval == 0 { Self::RETRY - 2 } else { self.next_try };
        (next..next + 2).contains(&self.blocks)
    }

    /// Book a block of `steps` run by `members` in `seconds`.
    pub fn book(&mut self, members: usize, steps: u64, seconds: f64) {
        self.steps += steps;
        if members > 1 {
            self.steps_shared += steps;
        }
        if steps < Self::TIMED {
            return;
        }
        if self.trying() && self.before_try.is_none() {
            // A try times the other size afresh: its last timing may be from
            // a thousand blocks ago, on a machine that has changed since.
            let alone = self.alone_faster();
            self.before_try = Some(alone);
            self.recent[usize::from(alone)] = Recent::default();
        }
        let switched = members != self.last;
        self.last = members;
        if !switched {
            self.recent[usize::from(members > 1)].push(1e9 * seconds / steps as f64);
        }
        self.count_block();
    }

    /// Count a timed block; after the last block of a try, plan the next one.
    fn count_block(&mut self) {
        let was_trying = self.trying();
        self.blocks += 1;
        if was_trying && !self.trying() {
            let interval = self.interval.max(Self::RETRY);
            let changed = self.before_try != Some(self.alone_faster());
            self.interval = if changed { Self::RETRY } else { (2 * interval).min(Self::MAX_RETRY) };
            self.next_try = self.blocks + self.interval - 2;
            self.before_try = None;
        }
    }
}

/// The last `Pace::RECENT` timings of one team size, oldest overwritten first.
#[derive(Clone, Copy, Debug, Default)]
struct Recent {
    ns_per_step: [f64; Pace::RECENT],
    len: usize,
    next: usize,
}

impl Recent {
    fn push(&mut self, ns: f64) {
        self.ns_per_step[self.next] = ns;
        self.next = (self.next + 1) % Pace::RECENT;
        self.len = (self.len + 1).min(Pace::RECENT);
    }

    /// The fastest of them (None: not timed since the last reset).
    fn best(&self) -> Option<f64> {
        self.ns_per_step[..self.len].iter().copied().reduce(f64::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pace_keeps_to_the_faster_size_and_retries_the_other() {
        let mut pace = Pace::default();
        // The whole team is timed first, then one thread; the first block of each
        // is not timed (it moves the particles between caches).
        for expect in [2, 2, 1, 1] {
            assert_eq!(pace.plan(2, 25).0, expect);
            pace.book(expect, 25, 25.0 * if expect == 2 { 100e-6 } else { 50e-6 });
        }
        // One thread is faster: it keeps to it, and tries two for two blocks after
        // RETRY blocks, then after twice as many each time nothing changes.
        let run = |pace: &mut Pace, blocks: u64, shared_us: f64| {
            let mut sizes = Vec::new();
            for _ in 0..blocks {
                let m = pace.plan(2, 25).0;
                sizes.push((pace.blocks, m));
                pace.book(m, 25, 25.0 * if m == 2 { shared_us } else { 50e-6 });
            }
            sizes
        };
        let on = |sizes: &[(u64, usize)], m: usize| -> Vec<u64> {
            sizes.iter().filter(|s| s.1 == m).map(|s| s.0).collect()
        };
        let sizes = run(&mut pace, 1000, 100e-6);
        assert_eq!(on(&sizes, 2), [30, 31, 94, 95, 222, 223, 478, 479, 990, 991]);
        // When the second core frees up, the next try (after the longest wait,
        // MAX_RETRY) finds it and the team goes back to two, trying one again
        // after RETRY blocks.
        let sizes = run(&mut pace, 1100, 30e-6);
        assert_eq!(on(&sizes, 2)[0], 992 + Pace::MAX_RETRY - 2);
        let alone_after: Vec<u64> = on(&sizes, 1).into_iter().filter(|&b| b > 2014).collect();
        assert_eq!(alone_after[..2], [2014 + Pace::RETRY, 2015 + Pace::RETRY]);
        assert_eq!(pace.plan(2, 25).0, 2);
        // Only a try, or a size's first timing, is cut short.
        assert_eq!(pace.plan(2, 2500).1, 2500);
        assert_eq!(Pace::default().plan(2, 2500).1, Pace::TRY_STEPS);
        assert_eq!(Pace::default().plan(1, 2500).1, 2500);
        assert_eq!(Pace::pinned().plan(2, 2500).1, 2500);
        assert_eq!(pace.plan(1, 25).0, 1);
        assert_eq!(pace.plan(2, 3).0, 2, "short blocks are not timed");
        assert!((0..100).all(|_| Pace::pinned().plan(2, 25).0 == 2));
    }

    #[test]
    fn one_slow_block_does_not_send_the_team_to_one_thread() {
        // Two threads at 30 µs a step, one at 50; one block between the first
        // timings and the first try is slowed to 200 µs (a pause of either core).
        let mut pace = Pace::default();
        let mut sizes = Vec::new();
        for block in 0..Pace::RETRY + 8 {
            let m = pace.plan(2, 25).0;
            sizes.push(m);
            let us = match (m, block) {
                (1, _) => 50e-6,
                (_, b) if b == Pace::RETRY / 2 => 200e-6,
                _ => 30e-6,
            };
            pace.book(m, 25, 25.0 * us);
        }
        let alone = sizes.iter().filter(|&&m| m == 1).count();
        assert_eq!(alone, 4, "one thread only for its first timing and one try: {sizes:?}");
        // A slowdown that lasts is left once the last RECENT blocks all show it.
        for _ in 0..Pace::RECENT {
            assert_eq!(pace.plan(2, 25).0, 2);
            pace.book(2, 25, 25.0 * 100e-6);
        }
        assert_eq!(pace.plan(2, 25).0, 1);
    }
}
