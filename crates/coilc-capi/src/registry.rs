//! The handle registry: what a `coilc_session *` is.
//!
//! A handle is not the session's address but an encoded `(slot, generation)`
//! pair (`(generation << 24) | ((slot + 1) << 3)`, so it is non-NULL and
//! 8-byte aligned). Slots live in chunks that are never freed, so looking
//! a handle up never touches freed memory, and a slot's generation grows
//! each time its session is freed, so a stale handle — freed, or freed and
//! its slot reused by a newer session — is told apart from a live one.
//!
//! Every call, per-sample ones included, first compares the handle's
//! generation with the slot's (a plain load: a stale handle is refused
//! as not live even while its slot's newer session is in use), then
//! *holds* its session for its duration: one compare-and-swap of the
//! slot's lock word from 0 to `BUSY` (no waiting; a session already held
//! by another thread is refused with `COILC_ERR_STATE`), released by a
//! plain store when the call returns. The swap is the one atomic
//! read-modify-write per call, and cannot be a plain store: it is what
//! makes two threads' calls on one session exclusive and what a racing
//! free waits on (mutual exclusion needs a read-modify-write or a
//! store–load fence on both sides).
//! `coilc_session_free` marks the slot `DEAD` only once it holds it,
//! waiting (yielding) while another thread's call is in flight, so a free
//! racing a `coilc_session_load` can neither free the session under the
//! load nor be lost.

use std::cell::UnsafeCell;
use std::ptr;
use std::sync::atomic::{AtomicPtr, AtomicU32, Ordering};
use std::sync::Mutex;

use crate::session::Session;

/// Slots per chunk.
const CHUNK: usize = 256;
/// Chunks: at most `CHUNKS · CHUNK` = 2²⁰ sessions alive at once.
const CHUNKS: usize = 4096;
/// Most sessions alive at once.
pub const MAX_SESSIONS: usize = CHUNK * CHUNKS;
/// Bits below the generation in a handle.
const GEN_SHIFT: u32 = 24;

/// The lock word: held by a call.
const BUSY: u32 = 1;
/// The lock word: no session in the slot (never created, or freed).
const DEAD: u32 = 1 << 31;

struct Slot {
    generation: AtomicU32,
    lock: AtomicU32,
    session: UnsafeCell<Option<Box<Session>>>,
}

// SAFETY: `session` is only touched by the thread that moved `lock` from
// 0 to BUSY (or by `insert`, while the slot is DEAD and off the free list,
// so no other thread can hold it); the lock's Acquire/Release orders the
// accesses.
unsafe impl Sync for Slot {}

static TABLE: [AtomicPtr<Slot>; CHUNKS] = [const { AtomicPtr::new(ptr::null_mut()) }; CHUNKS];

struct Alloc {
    next: usize,
    free: Vec<usize>,
}

static ALLOC: Mutex<Alloc> = Mutex::new(Alloc {
    next: 0,
    free: Vec::new(),
});

fn alloc() -> std::sync::MutexGuard<'static, Alloc> {
    // The allocator's fields are updated by single operations, so a
    // poisoned lock is still consistent.
    ALLOC.lock().unwrap_or_else(|p| p.into_inner())
}

fn gen_mask() -> usize {
    usize::MAX >> GEN_SHIFT
}

fn encode(slot: usize, generation: u32) -> usize {
    ((generation as usize & gen_mask()) << GEN_SHIFT) | ((slot + 1) << 3)
}

/// Why a handle was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// Not 8-byte aligned: not a handle.
    Misaligned,
    /// Never created, or freed (a stale handle).
    NotLive,
    /// Another thread's call holds the session right now.
    Busy,
}

fn slot(handle: usize) -> Result<(&'static Slot, usize), Refusal> {
    if handle & 7 != 0 {
        return Err(Refusal::Misaligned);
    }
    let idx1 = (handle >> 3) & ((1 << (GEN_SHIFT - 3)) - 1);
    if idx1 == 0 || idx1 > MAX_SESSIONS {
        return Err(Refusal::NotLive);
    }
    let idx = idx1 - 1;
    let chunk = TABLE[idx / CHUNK].load(Ordering::Acquire);
    if chunk.is_null() {
        return Err(Refusal::NotLive);
    }
    // SAFETY: a non-NULL chunk pointer is a leaked `[Slot; CHUNK]`, never
    // freed; `idx % CHUNK < CHUNK`.
    let s = unsafe { &*chunk.add(idx % CHUNK) };
    Ok((s, handle >> GEN_SHIFT))
}

/// A session held by the current call; released on drop.
pub struct Held {
    slot: &'static Slot,
}

impl Held {
    /// The held session.
    #[inline]
    pub fn get(&mut self) -> &mut Session {
        // SAFETY: this `Held` owns the slot's BUSY lock, and a slot is
        // held only while it has a session (checked in `hold`).
        unsafe { (*self.slot.session.get()).as_deref_mut() }.expect("a held slot has a session")
    }
}

impl Drop for Held {
    #[inline]
    fn drop(&mut self) {
        self.slot.lock.store(0, Ordering::Release);
    }
}

fn try_hold(handle: usize) -> Result<Held, (Refusal, Option<&'static Slot>)> {
    let (s, generation) = slot(handle).map_err(|r| (r, None))?;
    let current = |s: &Slot| s.generation.load(Ordering::Acquire) as usize & gen_mask();
    // A plain load first: a stale handle whose slot now holds a newer
    // session that another thread is using is stale, not busy.
    if current(s) != generation {
        return Err((Refusal::NotLive, None));
    }
    match s
        .lock
        .compare_exchange(0, BUSY, Ordering::Acquire, Ordering::Relaxed)
    {
        Ok(_) => {}
        Err(v) if v & DEAD != 0 => return Err((Refusal::NotLive, None)),
        // Freed and reused since the load above: stale as well.
        Err(_) if current(s) != generation => return Err((Refusal::NotLive, None)),
        Err(_) => return Err((Refusal::Busy, Some(s))),
    }
    let held = Held { slot: s };
    // Checked again after taking the lock: a slot freed and reused between
    // the first load and the swap has a newer generation (ABA on the lock
    // word).
    if current(s) != generation {
        return Err((Refusal::NotLive, None));
    }
    Ok(held)
}

/// Holds the session of `handle` for one call, without waiting.
#[inline]
pub fn hold(handle: usize) -> Result<Held, Refusal> {
    try_hold(handle).map_err(|(r, _)| r)
}

/// Registers `session` and returns its handle, or `None` when
/// [`MAX_SESSIONS`] are alive.
pub fn insert(session: Box<Session>) -> Option<usize> {
    let mut a = alloc();
    let idx = match a.free.pop() {
        Some(i) => i,
        None => {
            if a.next >= MAX_SESSIONS {
                return None;
            }
            let i = a.next;
            let c = i / CHUNK;
            if TABLE[c].load(Ordering::Acquire).is_null() {
                let chunk: Box<[Slot]> = (0..CHUNK)
                    .map(|_| Slot {
                        generation: AtomicU32::new(0),
                        lock: AtomicU32::new(DEAD),
                        session: UnsafeCell::new(None),
                    })
                    .collect();
                // Leaked on purpose: a handle look-up may read any slot at
                // any time, so slots are never freed.
                let p = Box::leak(chunk).as_mut_ptr();
                TABLE[c].store(p, Ordering::Release);
            }
            a.next += 1;
            i
        }
    };
    drop(a);
    let (s, _) = slot(encode(idx, 0)).ok()?;
    // SAFETY: the slot is DEAD (fresh, or freed) and off the free list:
    // no other thread can hold it until the lock word is cleared below.
    unsafe { *s.session.get() = Some(session) };
    let generation = s.generation.load(Ordering::Acquire);
    s.lock.store(0, Ordering::Release);
    Some(encode(idx, generation))
}

/// Frees the session of `handle`: waits while another thread's call holds
/// it, then drops it, bumps the slot's generation and recycles the slot.
/// A stale handle (double free) is refused.
pub fn remove(handle: usize) -> Result<(), Refusal> {
    let mut spins = 0u32;
    let held = loop {
        match try_hold(handle) {
            Ok(h) => break h,
            Err((Refusal::Busy, _)) => {
                spins = spins.saturating_add(1);
                if spins < 64 {
                    std::thread::yield_now();
                } else {
                    std::thread::sleep(std::time::Duration::from_micros(50));
                }
            }
            Err((r, _)) => return Err(r),
        }
    };
    let s = held.slot;
    // SAFETY: held (BUSY): no other thread touches the session.
    let session = unsafe { (*s.session.get()).take() };
    s.generation.fetch_add(1, Ordering::AcqRel);
    // Mark DEAD instead of releasing: the slot has no session now.
    std::mem::forget(held);
    s.lock.store(DEAD, Ordering::Release);
    drop(session);
    let idx = ((handle >> 3) & ((1 << (GEN_SHIFT - 3)) - 1)) - 1;
    alloc().free.push(idx);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn session() -> Box<Session> {
        let q = [0.0; 3];
        Box::new(Session::new(1, 2, 0.1, &q, &q, &q).unwrap())
    }

    fn slot_of(handle: usize) -> usize {
        (handle >> 3) & ((1 << (GEN_SHIFT - 3)) - 1)
    }

    /// Defect (found by the free-racing-per-sample-calls test): a freed
    /// handle whose slot was reused by a session that another call held at
    /// that moment was refused as *busy* (`COILC_ERR_STATE`), not as *not
    /// live*: the generation was compared only after the lock word.
    #[test]
    fn a_stale_handle_on_a_reused_held_slot_is_not_live() {
        // Another test may take the freed slot first; retry until the new
        // session lands in the old one's slot.
        for _ in 0..100 {
            let old = insert(session()).unwrap();
            remove(old).unwrap();
            let new = insert(session()).unwrap();
            if slot_of(new) != slot_of(old) {
                remove(new).unwrap();
                continue;
            }
            assert_ne!(new, old, "the reused slot has a new generation");
            let held = hold(new).unwrap();
            assert_eq!(hold(old).err(), Some(Refusal::NotLive));
            assert_eq!(hold(new).err(), Some(Refusal::Busy));
            drop(held);
            assert_eq!(hold(old).err(), Some(Refusal::NotLive));
            assert!(hold(new).is_ok());
            remove(new).unwrap();
            assert_eq!(remove(new), Err(Refusal::NotLive), "double free");
            return;
        }
        panic!("the freed slot was never reused");
    }
}
