//! [`PackedWorldSample`]: a `/world` sample of a fixed layout that moves through the
//! recorder's queue inline, with no heap buffer to fill, hand over and hand back.
//!
//! A [`WorldSample`] owns two `Vec`s of named bodies and contacts: about 550 bytes on the heap
//! for the serving world, plus the buffer's way back to the producer. A lock-step trial hands
//! every byte it records to the writer's core, and that handoff is what recording costs it
//! (BENCHMARKS.md, Recording), so a world whose bodies and contacts never change names them
//! once, in a `static` [`WorldLayout`], and sends only its numbers. The writer unpacks them into
//! a `WorldSample` and writes exactly the message that sample would have been.

use std::borrow::Cow;

use crate::types::{BodyPose, ContactForce, WorldSample};

/// Numbers a [`PackedWorldSample`] holds inline (the serving world needs 21: food and fork
/// position and velocity, the spoon's position, six contact forces). With the time and the
/// layout it fills the queue's 192-byte slot.
pub const PACKED_WORLD_VALUES: usize = 21;

/// The names and shape of a world's samples, the same for every sample (a `static`).
#[derive(Debug, PartialEq)]
pub struct WorldLayout {
    /// Bodies in order, each with whether its velocity is recorded (a body without one is
    /// written with velocity zero).
    pub bodies: &'static [(&'static str, bool)],
    /// Contacts in order: (first body, second body).
    pub contacts: &'static [(&'static str, &'static str)],
}

impl WorldLayout {
    /// How many numbers a sample of this layout holds: 3 per body position, 3 per recorded
    /// velocity, 1 per contact force.
    pub const fn values(&self) -> usize {
        let mut n = self.contacts.len();
        let mut i = 0;
        while i < self.bodies.len() {
            n += if self.bodies[i].1 { 6 } else { 3 };
            i += 1;
        }
        n
    }
}

/// A `/world` sample of a fixed [`WorldLayout`], owning no heap memory.
#[derive(Debug, Clone, PartialEq)]
pub struct PackedWorldSample {
    /// Sample time [ns].
    pub t_ns: u64,
    /// Names and shape of `values`.
    pub layout: &'static WorldLayout,
    /// In layout order: per body its position [m] and, if recorded, velocity [m/s]; then each
    /// contact's normal force [N]. Entries past [`WorldLayout::values`] are ignored.
    pub values: [f64; PACKED_WORLD_VALUES],
}

impl PackedWorldSample {
    /// An all-zero sample of `layout`.
    ///
    /// # Panics
    /// If `layout` holds more than [`PACKED_WORLD_VALUES`] numbers.
    pub fn new(layout: &'static WorldLayout) -> Self {
        assert!(
            layout.values() <= PACKED_WORLD_VALUES,
            "a packed world holds at most {PACKED_WORLD_VALUES} numbers, this layout needs {}",
            layout.values()
        );
        Self { t_ns: 0, layout, values: [0.0; PACKED_WORLD_VALUES] }
    }

    /// Writes the sample into `out` (emptied first) as the [`WorldSample`] it stands for;
    /// allocates nothing once `out` has room for the layout's bodies and contacts.
    pub fn unpack_into(&self, out: &mut WorldSample) {
        out.clear();
        out.t_ns = self.t_ns;
        let mut i = 0;
        let take3 = |i: &mut usize| {
            let v = [self.values[*i], self.values[*i + 1], self.values[*i + 2]];
            *i += 3;
            v
        };
        for &(name, has_velocity) in self.layout.bodies {
            let p = take3(&mut i);
            let v = if has_velocity { take3(&mut i) } else { [0.0; 3] };
            out.bodies.push(BodyPose { name: Cow::Borrowed(name), p, v });
        }
        for &(a, b) in self.layout.contacts {
            out.contacts.push(ContactForce {
                a: Cow::Borrowed(a),
                b: Cow::Borrowed(b),
                normal_force_n: self.values[i],
            });
            i += 1;
        }
    }

    /// The [`WorldSample`] this sample stands for (allocating).
    pub fn unpack(&self) -> WorldSample {
        let mut out =
            WorldSample::with_capacity(self.layout.bodies.len(), self.layout.contacts.len());
        self.unpack_into(&mut out);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    static LAYOUT: WorldLayout = WorldLayout {
        bodies: &[("food", true), ("spoon", false)],
        contacts: &[("food", "spoon"), ("spoon", "plate")],
    };

    /// Numbers come back in layout order, a body without velocity gets zero, and nothing past
    /// the layout's count is read.
    #[test]
    fn unpacks_in_layout_order() {
        assert_eq!(LAYOUT.values(), 6 + 3 + 2);
        let mut s = PackedWorldSample::new(&LAYOUT);
        s.t_ns = 7;
        for (i, v) in s.values.iter_mut().enumerate() {
            *v = i as f64;
        }
        let w = s.unpack();
        assert_eq!(w.t_ns, 7);
        assert_eq!(w.bodies.len(), 2);
        assert_eq!(
            (w.bodies[0].name.as_ref(), w.bodies[0].p, w.bodies[0].v),
            ("food", [0.0, 1.0, 2.0], [3.0, 4.0, 5.0])
        );
        assert_eq!(
            (w.bodies[1].name.as_ref(), w.bodies[1].p, w.bodies[1].v),
            ("spoon", [6.0, 7.0, 8.0], [0.0; 3])
        );
        let forces: Vec<_> =
            w.contacts.iter().map(|c| (c.a.as_ref(), c.b.as_ref(), c.normal_force_n)).collect();
        assert_eq!(forces, [("food", "spoon", 9.0), ("spoon", "plate", 10.0)]);
    }

    /// A layout with more numbers than a packed sample holds is refused with both counts.
    #[test]
    #[should_panic(expected = "at most 21 numbers, this layout needs 24")]
    fn refuses_an_oversized_layout() {
        static BIG: WorldLayout = WorldLayout {
            bodies: &[("a", true), ("b", true), ("c", true), ("d", true)],
            contacts: &[],
        };
        let _ = PackedWorldSample::new(&BIG);
    }
}
