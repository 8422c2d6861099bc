//! How a user guards a fleet design in CI with shoal: run the scenarios headless and assert on
//! what matters. `cargo run --example fleet_in_ci` runs the same checks as a program; put the
//! body of `main` in a `#[test]` to have `cargo test` run it.

use shoal::core::ViolationKind;
use shoal::testing::Trial;

fn main() {
    // The ideal law on the paper's section 5.2 gathers the fleet and keeps every point out.
    Trial::from_file("scenarios/paper-5-2.toml")
        .assert_pass()
        .assert_gathered_within(30.0)
        .assert_min_point_clearance(0.2);

    // Five BlueROV2 with the hull-aware law: no hull touches anything.
    Trial::from_file("scenarios/fleet-5-bluerov2-hull-aware.toml").assert_pass().assert_min_hull_clearance(0.0);

    // The point-protecting law on the same fleet must keep failing until hulls are protected:
    // a regression guard for the known hazard.
    let t = Trial::from_file("scenarios/fleet-5-bluerov2.toml");
    t.assert_fail();
    assert!(t.summary.violations.iter().any(|v| v.kind == ViolationKind::Hull), "the hazard is hull contact");
    println!("fleet checks passed");
}
