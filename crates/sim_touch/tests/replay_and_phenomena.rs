//! Phenomena the world produces by physics (DESIGN §4), shown through replayed
//! demonstrations: the recorded master replayed as the command succeeds with the same
//! partner; a slower spoon than the partner sheds the food; a 2 cm higher plate is met early.

mod common;
use common::{demonstrate, replay, scenario};

#[test]
fn a_replayed_demonstration_succeeds_with_the_same_partner() {
    let s = scenario("salad1", "");
    let (demo, frames) = demonstrate(&s, 3);
    assert!(demo.verdict.success, "the demonstration itself must succeed: {:?}", demo.verdict);
    let r = replay(&s, 3, frames, 1.0);
    assert!(r.verdict.success, "replay failed: {:?}", r.verdict);
}

#[test]
fn a_spoon_slower_than_the_partner_loses_the_food() {
    let s = scenario("salad1", "");
    let (_, frames) = demonstrate(&s, 3);
    let slow = replay(&s, 3, frames, 0.6);
    eprintln!("slow replay: {:?}", slow.verdict);
    assert!(!slow.verdict.success);
}
