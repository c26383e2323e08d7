//! Allocation-free event text for the loop thread. `recorder::EventRecord::detail` is a
//! `String`; the loop takes one with preallocated capacity from a pool (an SPSC ring), writes
//! into it without growing it, and hands it to the recorder, whose writer thread frees it.
//! The control thread refills the pool. An empty pool drops the event and counts it.

use std::fmt::{self, Write};

use rtrb::{Consumer, Producer, RingBuffer};

/// Capacity of each pooled string [bytes]; longer details are truncated.
pub const DETAIL_CAPACITY: usize = 192;

/// The loop's end: takes strings.
pub struct EventPool {
    strings: Consumer<String>,
    dropped: u64,
}

/// The refilling end (control thread).
pub struct EventPoolFiller {
    strings: Producer<String>,
}

/// A pool of `size` strings, full.
pub fn pool(size: usize) -> (EventPool, EventPoolFiller) {
    let (producer, consumer) = RingBuffer::new(size.max(1));
    let mut filler = EventPoolFiller { strings: producer };
    filler.refill();
    (EventPool { strings: consumer, dropped: 0 }, filler)
}

impl EventPoolFiller {
    /// Tops the pool up (allocates; not for the loop thread).
    pub fn refill(&mut self) {
        while self.strings.slots() > 0 {
            if self.strings.push(String::with_capacity(DETAIL_CAPACITY)).is_err() {
                break;
            }
        }
    }
}

/// Writes into a `String` without ever growing it.
struct Bounded<'a>(&'a mut String);

impl Write for Bounded<'_> {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let room = self.0.capacity() - self.0.len();
        let mut n = s.len().min(room);
        while !s.is_char_boundary(n) {
            n -= 1;
        }
        self.0.push_str(&s[..n]);
        Ok(())
    }
}

impl EventPool {
    /// A detail string formatted from `args`, or `None` (counted) when the pool is empty.
    pub fn format(&mut self, args: fmt::Arguments<'_>) -> Option<String> {
        match self.strings.pop() {
            Ok(mut s) => {
                s.clear();
                let _ = Bounded(&mut s).write_fmt(args);
                Some(s)
            }
            Err(_) => {
                self.dropped += 1;
                None
            }
        }
    }

    /// Events dropped for want of a string.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Counts an event dropped elsewhere (e.g. the recorder refused it).
    pub fn count_dropped(&mut self) {
        self.dropped += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strings_are_formatted_within_their_capacity_and_the_pool_runs_dry() {
        let (mut pool, mut filler) = pool(2);
        let long = "x".repeat(500);
        let a = pool.format(format_args!("stale after {} ms {long}", 61)).unwrap();
        assert!(a.starts_with("stale after 61 ms xx"));
        assert_eq!(a.len(), a.capacity(), "filled to capacity, never grown");
        assert_eq!(a.capacity(), DETAIL_CAPACITY);
        assert!(pool.format(format_args!("b")).is_some());
        assert!(pool.format(format_args!("c")).is_none());
        assert_eq!(pool.dropped(), 1);
        filler.refill();
        assert_eq!(pool.format(format_args!("d")).as_deref(), Some("d"));
    }
}
