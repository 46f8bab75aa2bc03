//! The threads of one simulation: a team whose members all run the same block
//! of steps, each on its own pieces of the particles (see `neighbour::Piece`),
//! meeting at a barrier once per step and a few times per neighbour-list build.
//!
//! Why not rayon's parallel iterators for this: at the paper's N = 1470 a step
//! takes ~35-50 µs, and handing each of a step's parallel regions to a sleeping
//! worker costs several µs and varies from run to run. A team enters one region
//! per block of steps and crosses a spinning barrier (~0.1 µs) between steps.
//! Its helper thread is the team's own, so a barrier can never wait on a thread
//! that is busy with someone else's work. Between blocks, while the leader
//! samples a run's observers, the helper spins for the next block (~1 ms)
//! before it parks: a helper woken from sleep at every block (as a rayon
//! pool's was) cost a run's blocks up to 200 µs each.
//!
//! Sharing rule, which every `unsafe` access below relies on: between two
//! barriers, each datum is either only read, by anyone, or written by exactly
//! one member (its owner in that phase) and read by no other.

use std::cell::{Cell, UnsafeCell};
use std::ops::Range;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::thread::{JoinHandle, Thread};

use crossbeam_utils::CachePadded;

use crate::sim::neighbour::piece::PIECES;

/// Largest team.
pub const MAX_TEAM: usize = 2;

pub struct Team {
    size: usize,
    crew: Arc<Crew>,
    helper: Option<Helper>,
    /// The last round of claims the team has run.
    rounds: AtomicU64,
}

/// What the members share: the barrier, the claims, and the mailbox through
/// which the leader hands each block to the helper.
struct Crew {
    barrier: Barrier,
    /// Per piece, the last round of [`Member::claim`] that took it.
    claims: [CachePadded<AtomicU64>; PIECES],
    /// The helper's part of the block posted last. Written by the leader only
    /// while the helper has done every block posted before (`done == posted`).
    job: UnsafeCell<Option<Job>>,
    /// Blocks posted, and blocks the helper has finished.
    posted: CachePadded<AtomicU64>,
    done: CachePadded<AtomicU64>,
    /// The helper's part of a block panicked.
    panicked: AtomicBool,
    /// The team is being dropped: the helper ends.
    closing: AtomicBool,
    /// A block is posted and not yet finished.
    busy: AtomicBool,
}

/// A block's work for a member of the given rank. Its lifetime is erased: the
/// leader does not leave `run_with`, even by unwinding, until the helper has
/// finished it.
type Job = &'static (dyn Fn(usize) + Sync);

// SAFETY: `job` is written by the leader and read by the helper only in turns,
// ordered by `posted` and `done` (see `Team::run_with` and `serve`).
unsafe impl Sync for Crew {}

struct Helper {
    thread: Thread,
    handle: JoinHandle<()>,
}

impl Team {
    /// A team of `size` members (clamped to 1..=MAX_TEAM): the calling thread
    /// and a helper thread that serves only this team.
    pub fn new(size: usize) -> Team {
        let crew = |size| Crew {
            barrier: Barrier::new(size),
            claims: std::array::from_fn(|_| CachePadded::new(AtomicU64::new(0))),
            job: UnsafeCell::new(None),
            posted: CachePadded::new(AtomicU64::new(0)),
            done: CachePadded::new(AtomicU64::new(0)),
            panicked: AtomicBool::new(false),
            closing: AtomicBool::new(false),
            busy: AtomicBool::new(false),
        };
        let size = size.clamp(1, MAX_TEAM);
        let shared = Arc::new(crew(size));
        let helper = (size > 1).then(|| {
            let served = Arc::clone(&shared);
            let spawned =
                std::thread::Builder::new().name("vibrobed-team".into()).spawn(move || serve(&served));
            spawned.ok().map(|handle| Helper { thread: handle.thread().clone(), handle })
        });
        match helper.flatten() {
            Some(helper) => Team { size, crew: shared, helper: Some(helper), rounds: AtomicU64::new(0) },
            // A helper that could not start leaves a team of one.
            None => Team { size: 1, crew: Arc::new(crew(1)), helper: None, rounds: AtomicU64::new(0) },
        }
    }

    /// A team of as many members as the current rayon pool has threads (so
    /// `--threads` and `ThreadPool::install` set it), at most MAX_TEAM.
    pub fn for_current_pool() -> Team {
        Team::new(rayon::current_num_threads())
    }

    pub fn size(&self) -> usize {
        self.size
    }

    /// Runs `work` on every member at once and returns member 0's result (the
    /// members compute every shared decision identically, so theirs agree).
    pub fn run<R: Send>(&self, work: impl Fn(&Member) -> R + Sync) -> R {
        self.run_with(self.size, work)
    }

    /// The same with `members` (1 or the team's size) taking part: the caller
    /// alone does every piece when it is 1, with the same bits.
    pub fn run_with<R: Send>(&self, members: usize, work: impl Fn(&Member) -> R + Sync) -> R {
        let crew = &*self.crew;
        let rounds = self.rounds.load(Ordering::Relaxed);
        let member = |rank| Member { rank, size: self.size, crew, round: Cell::new(rounds) };
        let Some(helper) = self.helper.as_ref().filter(|_| members > 1) else {
            return work(&Member { size: 1, ..member(0) });
        };
        let part = |rank| {
            let m = member(rank);
            let _poison = PoisonOnPanic(&crew.barrier);
            work(&m);
        };
        let part: &(dyn Fn(usize) + Sync) = &part;
        // One mailbox: a second block posted from another thread, or from
        // within this block's work, would overwrite the job the helper reads.
        let nested = crew.busy.swap(true, Ordering::Acquire);
        assert!(!nested, "a team runs one block at a time, and none from within another");
        // SAFETY: the helper has done every earlier block, so it does not read
        // `job` now; the guard below keeps `part` alive until it has done this one.
        unsafe { *crew.job.get() = Some(std::mem::transmute::<&(dyn Fn(usize) + Sync), Job>(part)) };
        let ticket = crew.posted.fetch_add(1, Ordering::Release) + 1;
        helper.thread.unpark();
        let finished = AwaitHelper { crew, ticket };
        let m = member(0);
        let result = {
            let _poison = PoisonOnPanic(&crew.barrier);
            work(&m)
        };
        drop(finished);
        assert!(!crew.panicked.load(Ordering::Relaxed), "the helper thread of the team panicked");
        // Every member has run as many rounds (they claim in the same phases).
        self.rounds.store(m.round.get(), Ordering::Relaxed);
        result
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        if let Some(helper) = self.helper.take() {
            self.crew.closing.store(true, Ordering::Release);
            helper.thread.unpark();
            // Its panics were reported by the blocks they happened in.
            let _ = helper.handle.join();
        }
    }
}

/// The helper's life: wait for a block, do its part, say so, until the team
/// is dropped. It spins for the next block as long as a barrier would, since
/// between a run's blocks the leader is busy for tens of µs, then parks.
fn serve(crew: &Crew) {
    let mut seen = 0;
    loop {
        let mut spins = 0u32;
        loop {
            if crew.closing.load(Ordering::Acquire) {
                return;
            }
            let posted = crew.posted.load(Ordering::Acquire);
            if posted != seen {
                seen = posted;
                break;
            }
            if spins < Barrier::SPINS {
                spins += 1;
                std::hint::spin_loop();
            } else {
                // The leader unparks after every post, so this cannot miss one.
                std::thread::park();
            }
        }
        // SAFETY: posted (acquired above) after the leader wrote it, and not
        // written again until `done` says this block is finished.
        let job = unsafe { *crew.job.get() }.expect("a posted block has a job");
        if catch_unwind(AssertUnwindSafe(|| job(1))).is_err() {
            crew.panicked.store(true, Ordering::Relaxed);
        }
        crew.done.store(seen, Ordering::Release);
    }
}

/// Waits, when dropped, until the helper has finished block `ticket`, then
/// frees the mailbox: on the way out of `run_with`, and on the way out of a
/// leader that panicked (its poisoned barrier makes the helper panic out of
/// the block in turn).
struct AwaitHelper<'a> {
    crew: &'a Crew,
    ticket: u64,
}

impl Drop for AwaitHelper<'_> {
    fn drop(&mut self) {
        let mut spins = 0u32;
        while self.crew.done.load(Ordering::Acquire) < self.ticket {
            if spins < Barrier::SPINS {
                spins += 1;
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
        self.crew.busy.store(false, Ordering::Release);
    }
}

/// One member's view of the team.
pub struct Member<'t> {
    pub rank: usize,
    pub size: usize,
    crew: &'t Crew,
    /// Rounds of claims this member has run, counted on from the team's.
    round: Cell<u64>,
}

impl Member<'_> {
    /// Wait until every member has got here.
    #[inline]
    pub fn sync(&self) {
        if self.size > 1 {
            self.crew.barrier.wait();
        }
    }

    /// The pieces this member does in a phase that gives each member its own
    /// (see [`PIECES`]): the left ones, or the right ones, or all in a team of one.
    #[inline]
    pub fn pieces(&self) -> Range<usize> {
        let per = PIECES / self.size;
        self.rank * per..(self.rank + 1) * per
    }

    /// The pieces this member takes in a phase where members take them as they
    /// come free: member 0 from the left, member 1 from the right, until they
    /// meet. Every member must start the same phases' claims, and what a claimed
    /// piece reads must be complete at a barrier before the claims: the member
    /// that wrote it need not be the one that takes it.
    #[inline]
    pub fn claim(&self) -> impl Iterator<Item = usize> + '_ {
        let round = self.round.get() + 1;
        self.round.set(round);
        let shared = self.size > 1;
        (0..PIECES)
            .map(move |k| if self.rank == 0 { k } else { PIECES - 1 - k })
            // The other member took this piece, so all beyond it from here.
            .take_while(move |&h| !shared || self.crew.claims[h].fetch_max(round, Ordering::AcqRel) < round)
    }

    /// True for the member that does the team's serial work.
    #[inline]
    pub fn leads(&self) -> bool {
        self.rank == 0
    }
}

/// A sense-counting barrier that spins briefly, then yields the core: on a
/// quiet machine the other member arrives within a µs, on a busy one waiting
/// must not take the core from it.
struct Barrier {
    size: usize,
    arrived: AtomicUsize,
    generation: AtomicUsize,
    poisoned: AtomicBool,
}

impl Barrier {
    /// Pauses before a waiting member yields: ~1 ms.
    const SPINS: u32 = 20_000;

    fn new(size: usize) -> Barrier {
        Barrier {
            size,
            arrived: AtomicUsize::new(0),
            generation: AtomicUsize::new(0),
            poisoned: AtomicBool::new(false),
        }
    }

    fn wait(&self) {
        // The generation cannot move on before this member arrives, so reading it
        // first is race-free.
        let generation = self.generation.load(Ordering::Acquire);
        if self.arrived.fetch_add(1, Ordering::AcqRel) + 1 == self.size {
            self.arrived.store(0, Ordering::Relaxed);
            self.generation.store(generation.wrapping_add(1), Ordering::Release);
            return;
        }
        // Checked at every pause (~0.05 µs) for the first SPINS, since a step's
        // wait is a few µs at most and a growing backoff would oversleep it;
        // then the core is offered to others between checks.
        let mut spins = 0u32;
        while self.generation.load(Ordering::Acquire) == generation {
            // A member that panicked will never arrive: fail instead of hanging.
            assert!(!self.poisoned.load(Ordering::Relaxed), "another member of the thread team panicked");
            if spins < Self::SPINS {
                spins += 1;
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
    }
}

/// Marks the barrier poisoned if its member unwinds.
struct PoisonOnPanic<'a>(&'a Barrier);

impl Drop for PoisonOnPanic<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.poisoned.store(true, Ordering::Relaxed);
        }
    }
}

// SAFETY: access follows the sharing rule of this module; T moves between threads.

// SAFETY: access follows the sharing rule of this module.

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::shared::Disjoint;

    #[test]
    fn members_meet_at_every_barrier_and_write_their_own_shares() {
        let team = Team::new(2);
        assert_eq!(team.size(), 2);
        let mut data = vec![0u64; 1000];
        let (rounds, piece) = (1000, 1000 / PIECES);
        let view = Disjoint::new(&mut data);
        // Several regions, as a run's blocks: claims go on from the last one's.
        let mut sums = Vec::new();
        for region in 0..3 {
            sums.extend(team.run(|m| {
                let mut seen = Vec::new();
                for round in 0..rounds {
                    let r = region * rounds + round;
                    // Each member's own pieces, then pieces as they come free.
                    let pieces: Vec<usize> =
                        if r % 2 == 0 { m.pieces().collect() } else { m.claim().collect() };
                    // SAFETY: each piece is one member's, then all read after the barrier.
                    for h in pieces {
                        for x in unsafe { view.part(h * piece..(h + 1) * piece) } {
                            *x += r;
                        }
                    }
                    m.sync();
                    seen.push(unsafe { view.whole() }.iter().sum::<u64>());
                    m.sync();
                }
                seen
            }));
        }
        // After round r every element holds 0 + 1 + ... + r: a member that ran
        // ahead of the barrier, a piece taken twice or by no one would show.
        for (r, s) in sums.iter().enumerate() {
            let r = r as u64;
            assert_eq!(*s, 1000 * r * (r + 1) / 2, "round {r}");
        }
    }

    /// Whether a block of `work` on `team` panics.
    fn panics(team: &Team, work: impl Fn(&Member) + Sync) -> bool {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| team.run(work))).is_err()
    }

    #[test]
    fn a_panicking_member_fails_the_team_instead_of_hanging_it() {
        let team = Team::new(2);
        let failed = panics(&team, |m| {
            if m.rank == 1 {
                panic!("member 1 fails");
            }
            m.sync();
        });
        assert!(failed);
    }

    #[test]
    fn a_panicking_leader_waits_for_its_helper_to_leave_the_block() {
        // The helper's part borrows the leader's frame: the leader must not
        // unwind out of `run` while the helper is still in the block.
        let team = Team::new(2);
        let failed = panics(&team, |m| {
            if m.leads() {
                panic!("the leader fails");
            }
            std::thread::sleep(std::time::Duration::from_millis(50));
            m.sync();
        });
        assert!(failed);
        let (posted, done) =
            (team.crew.posted.load(Ordering::Acquire), team.crew.done.load(Ordering::Acquire));
        assert_eq!((posted, done), (1, 1), "the helper had not finished when the leader left");
        assert!(
            team.crew.panicked.load(Ordering::Relaxed),
            "the helper panicked out at the poisoned barrier"
        );
    }

    #[test]
    fn a_block_posted_from_within_a_block_is_refused() {
        // The team has one mailbox: a nested block would overwrite the job
        // the helper is reading.
        let team = Team::new(2);
        let failed = panics(&team, |m| {
            if m.leads() {
                team.run(|_| ());
            }
        });
        assert!(failed);
        assert_eq!(team.crew.posted.load(Ordering::Acquire), 1, "the nested block was posted");
    }

    #[test]
    fn a_helper_serves_block_after_block_and_ends_with_its_team() {
        // Blocks far apart (the helper parks between them) and back to back.
        let team = Team::new(2);
        for gap_ms in [0, 5, 0, 0, 5] {
            std::thread::sleep(std::time::Duration::from_millis(gap_ms));
            let ranks = std::sync::Mutex::new(Vec::new());
            team.run(|m| {
                ranks.lock().unwrap().push(m.rank);
                m.sync();
            });
            let mut ranks = ranks.into_inner().unwrap();
            ranks.sort();
            assert_eq!(ranks, [0, 1]);
        }
        assert_eq!(team.run_with(1, |m| m.size), 1, "a block of one leaves the helper out");
        assert_eq!(team.crew.done.load(Ordering::Acquire), 5);
        let crew = Arc::downgrade(&team.crew);
        drop(team);
        // Dropping the team has ended and joined its helper, the crew's other owner.
        assert!(crew.upgrade().is_none(), "the helper thread outlived its team");
    }
}
