//! Mecanum robots under rapier: hops end on their waypoints within the wheel limits, walls block,
//! collisions are counted, and the same inputs give the same motion.

use pcdp_map::{Cell, CellXY, OccupancyGrid};
use pcdp_sim::physics::{PhysicsConfig, RobotWorld};

fn empty(cells: usize) -> OccupancyGrid {
    OccupancyGrid::filled(cells, cells, Cell::Free)
}

#[test]
fn a_straight_hop_ends_on_its_waypoint_within_the_wheel_limits() {
    let config = PhysicsConfig::default();
    let mut world = RobotWorld::new(&empty(100), &[[5.0, 5.0]], config);
    let target = [13.0, 5.0];
    let m = config.mecanum;
    let mut previous = world.wheel_speeds(0);
    let mut steps = 0;
    while steps < 2000 {
        world.step(&[Some(target)]);
        let w = world.wheel_speeds(0);
        assert!(w.amax() <= m.max_wheel_speed + 1e-9, "speed limit");
        assert!(
            (w - previous).amax() <= m.max_wheel_accel * config.dt_s + 1e-9,
            "accel limit"
        );
        previous = w;
        steps += 1;
        let p = world.position(0);
        if (p[0] - target[0]).hypot(p[1] - target[1]) < 0.01 && world.speed(0) < 0.01 {
            break;
        }
    }
    let p = world.position(0);
    assert!(
        (p[0] - target[0]).hypot(p[1] - target[1]) < 0.05,
        "ended at {p:?}"
    );
    // 8 m at 1.5 m/s top speed: more than 5.3 s, well under 10 s.
    assert!(
        world.time_s() > 5.3 && world.time_s() < 10.0,
        "{} s",
        world.time_s()
    );
    let driven = world.driven_m()[0];
    assert!((driven - 8.0).abs() < 0.1, "driven {driven} m");

    let mut other = RobotWorld::new(&empty(100), &[[5.0, 5.0]], config);
    let hop = other.drive(&[target]);
    assert_eq!(hop.reached, vec![true]);
    let q = other.position(0);
    assert!((q[0] - target[0]).hypot(q[1] - target[1]) < 0.05);
}

#[test]
fn a_hop_into_a_wall_is_blocked_and_reported() {
    let mut grid = empty(100);
    for y in 0..100 {
        grid.set(CellXY::new(40, y), Cell::Occupied); // a wall at x = 16..16.4 m
    }
    let mut world = RobotWorld::new(&grid, &[[12.0, 20.0]], PhysicsConfig::default());
    let hop = world.drive(&[[20.0, 20.0]]);
    assert_eq!(hop.reached, vec![false]);
    let p = world.position(0);
    assert!(p[0] < 16.0 - 0.2, "stopped before the wall at {p:?}");
    assert_eq!(world.counts().wall_contacts, 1);
    assert_eq!(world.counts().collisions, 0);
}

#[test]
fn two_robots_driven_into_each_other_count_one_collision() {
    let blind = PhysicsConfig {
        yield_m: None,
        ..PhysicsConfig::default()
    };
    let mut world = RobotWorld::new(&empty(100), &[[10.0, 20.0], [20.0, 20.0]], blind);
    let hop = world.drive(&[[20.0, 20.0], [10.0, 20.0]]);
    assert_eq!(hop.reached, vec![false, false]);
    let c = world.counts();
    assert_eq!(c.collisions, 1, "{c:?}");
    assert_eq!(c.near_misses, 1, "{c:?}");
    assert_eq!(c.wall_contacts, 0);
}

#[test]
fn yielding_robots_stop_short_of_each_other() {
    let mut world = RobotWorld::new(
        &empty(100),
        &[[10.0, 20.0], [20.0, 20.0]],
        PhysicsConfig::default(),
    );
    let hop = world.drive(&[[20.0, 20.0], [10.0, 20.0]]);
    assert_eq!(hop.reached, vec![false, false]);
    let c = world.counts();
    assert_eq!(c.collisions, 0, "{c:?}");
    let (a, b) = (world.position(0), world.position(1));
    assert!(b[0] - a[0] > 0.5, "they keep apart: {a:?} {b:?}");
}

#[test]
fn the_same_inputs_give_the_same_motion_bit_for_bit() {
    let run = || {
        let map =
            pcdp_map::generate(&pcdp_map::GeneratorParams::for_size(60.0).unwrap(), 2).unwrap();
        let mut world = RobotWorld::new(
            &map.truth,
            &[[30.0, 30.0], [31.0, 30.0]],
            PhysicsConfig::default(),
        );
        world.drive(&[[34.0, 30.0], [31.0, 26.0]]);
        world.drive(&[[34.0, 34.0], [27.0, 26.0]]);
        (
            world.position(0),
            world.position(1),
            world.time_s(),
            world.counts(),
        )
    };
    let (a, b) = (run(), run());
    assert_eq!(a.0.map(f64::to_bits), b.0.map(f64::to_bits));
    assert_eq!(a.1.map(f64::to_bits), b.1.map(f64::to_bits));
    assert_eq!(a.2.to_bits(), b.2.to_bits());
    assert_eq!(a.3, b.3);
}

#[test]
fn physics_episodes_complete_and_drive_about_their_lattice_travel() {
    use pcdp_sim::planners::planner_by_name;
    use pcdp_sim::{Episode, EpisodeConfig};

    let map = pcdp_map::generate(&pcdp_map::GeneratorParams::for_size(60.0).unwrap(), 1).unwrap();
    let config = EpisodeConfig {
        agents: 2,
        physics: Some(PhysicsConfig::default()),
        ..EpisodeConfig::default()
    };
    let mut planner = planner_by_name("nearest", 0).unwrap();
    let m = Episode::new(map, &config).unwrap().run(planner.as_mut());
    assert!(m.success, "{m:?}");
    let ph = m.physics.expect("physics metrics");
    assert!(ph.makespan_s > 0.0);
    for (driven, travel) in ph.driven_m.iter().zip(&m.travel_m) {
        assert!(
            (driven - travel).abs() <= 0.1 * travel + 1.0,
            "driven {driven} vs lattice {travel}"
        );
    }
}

#[test]
fn robots_that_keep_yielding_to_each_other_step_aside_and_finish() {
    use pcdp_map::generator::{GeneratorParams, generate};
    use pcdp_sim::planners::planner_by_name;
    use pcdp_sim::{Episode, EpisodeConfig};

    // Generated 140 m map 18: two of four `nearest` robots start head on in a corridor and,
    // without stepping aside, yielded to each other for the whole episode (850 blocked hops).
    let map = generate(&GeneratorParams::for_size(140.0).unwrap(), 18).unwrap();
    let config = EpisodeConfig {
        agents: 4,
        physics: Some(PhysicsConfig::default()),
        ..EpisodeConfig::default()
    };
    let m = Episode::new(map, &config)
        .unwrap()
        .run(planner_by_name("nearest", 0).unwrap().as_mut());
    let p = m.physics.expect("physics metrics");
    assert!(m.success, "explored {}", m.explored_rate);
    assert!(p.blocked_hops < 50, "{} blocked hops", p.blocked_hops);
    assert!(m.travel_m.iter().all(|&t| t > 50.0), "{:?}", m.travel_m);
}
