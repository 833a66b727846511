//! Mecanum robots in a rapier world built from the true map.
//!
//! Walls are static cuboids ([`wall_rects`]); each robot is a dynamic body with a rectangular
//! footprint and locked heading (a mecanum base translates in any direction without turning).
//! Every physics step a tracking controller asks for a velocity towards the robot's waypoint
//! (bounded so it can stop in time), the wheel kinematics turn it into wheel speeds within their
//! speed and acceleration limits, and the twist those wheels produce is the body's velocity;
//! rapier resolves contacts. A robot waits while another one is close ahead of it
//! ([`PhysicsConfig::yield_m`]). Contacts between robots (collisions) and with walls, and robots
//! closer than a safety distance (near misses), are counted once per encounter.

use std::collections::BTreeSet;

use nalgebra::Vector3;
use pcdp_graph::LatticeId;
use pcdp_graph::lattice::Lattice;
use pcdp_map::{CELL_SIZE_M, OccupancyGrid};
use rapier2d::prelude::*;

use super::mecanum::{Mecanum, WheelSpeeds};
use super::walls::{CellRect, wall_rects};

/// Settings of the physics layer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhysicsConfig {
    /// The wheel base.
    pub mecanum: Mecanum,
    /// Footprint length and width (m).
    pub footprint_m: [f64; 2],
    /// Physics time step (s).
    pub dt_s: f64,
    /// A hop ends when the robot is this close to its waypoint (m) and slower than 0.1 m/s.
    pub tolerance_m: f64,
    /// Robots whose centres come closer than this (m) count a near miss.
    pub safety_m: f64,
    /// Proportional gain of the tracking controller (1/s).
    pub gain: f64,
    /// A robot waits while another robot's centre is closer than this (m) plus twice its own
    /// stopping distance ahead of it (in its direction of travel); None drives blindly (robots
    /// then push each other).
    pub yield_m: Option<f64>,
}

impl PhysicsConfig {
    /// The radius of the circle around the footprint (m): the edge clearance a robot needs.
    pub fn footprint_radius_m(&self) -> f64 {
        self.footprint_m[0].hypot(self.footprint_m[1]) / 2.0
    }
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        Self {
            mecanum: Mecanum::default(),
            footprint_m: [0.5, 0.4],
            dt_s: 0.02,
            tolerance_m: 0.03,
            safety_m: 0.8,
            gain: 3.0,
            yield_m: Some(0.9),
        }
    }
}

/// Encounters counted so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ContactCounts {
    /// Robot-robot contacts (each pair counts once until it separates).
    pub collisions: usize,
    /// Robot-wall contacts.
    pub wall_contacts: usize,
    /// Robot pairs closer than the safety distance (once until they part).
    pub near_misses: usize,
}

/// How every robot's hop ended.
#[derive(Clone, Debug, PartialEq)]
pub struct HopOutcome {
    /// Per robot: whether it reached its waypoint (false: blocked, timed out).
    pub reached: Vec<bool>,
    /// Simulated seconds the hop took (until the last robot finished or gave up).
    pub duration_s: f64,
}

/// The centre (m) of cell `(x, y)`.
pub fn cell_centre_m(x: i32, y: i32) -> [f64; 2] {
    [
        (f64::from(x) + 0.5) * CELL_SIZE_M,
        (f64::from(y) + 0.5) * CELL_SIZE_M,
    ]
}

/// The centres (m) of lattice nodes: where robots stand on them.
pub fn node_centres_m(lattice: &Lattice, nodes: &[LatticeId]) -> Vec<[f64; 2]> {
    nodes
        .iter()
        .map(|&n| {
            let c = lattice.cell(n);
            cell_centre_m(c.x, c.y)
        })
        .collect()
}

/// Robots and walls in one rapier world.
pub struct RobotWorld {
    config: PhysicsConfig,
    walls: Vec<CellRect>,
    world: PhysicsWorld,
    bodies: Vec<RigidBodyHandle>,
    wheels: Vec<WheelSpeeds>,
    driven_m: Vec<f64>,
    time_s: f64,
    touching: BTreeSet<(u32, u32)>,
    near: BTreeSet<(usize, usize)>,
    counts: ContactCounts,
    wall_s: f64,
}

impl RobotWorld {
    /// A world with the walls of `truth` and one robot at each position (m), at rest.
    pub fn new(truth: &OccupancyGrid, starts: &[[f64; 2]], config: PhysicsConfig) -> Self {
        Self::from_parts(wall_rects(truth), starts, config)
    }

    fn from_parts(walls: Vec<CellRect>, starts: &[[f64; 2]], config: PhysicsConfig) -> Self {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::ZERO;
        world.integration_parameters.dt = config.dt_s as Real;
        let ground = world.insert_body(RigidBodyBuilder::fixed());
        let s = CELL_SIZE_M as Real;
        for r in &walls {
            let (hx, hy) = (
                (r.x1 - r.x0) as Real * s / 2.0,
                (r.y1 - r.y0) as Real * s / 2.0,
            );
            let collider = ColliderBuilder::cuboid(hx, hy)
                .translation(Vector::new(r.x0 as Real * s + hx, r.y0 as Real * s + hy))
                .friction(0.0)
                .user_data(0);
            world
                .colliders
                .insert_with_parent(collider, ground, &mut world.bodies);
        }
        let [len, width] = config.footprint_m;
        let bodies = starts
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let body = RigidBodyBuilder::dynamic()
                    .translation(Vector::new(p[0] as Real, p[1] as Real))
                    .lock_rotations()
                    .can_sleep(false);
                let collider = ColliderBuilder::cuboid(len as Real / 2.0, width as Real / 2.0)
                    .friction(0.0)
                    .restitution(0.0)
                    .user_data(i as u128 + 1);
                world.insert(body, collider).0
            })
            .collect();
        let n = starts.len();
        Self {
            config,
            walls,
            world,
            bodies,
            wheels: vec![WheelSpeeds::zeros(); n],
            driven_m: vec![0.0; n],
            time_s: 0.0,
            touching: BTreeSet::new(),
            near: BTreeSet::new(),
            counts: ContactCounts::default(),
            wall_s: 0.0,
        }
    }

    /// The settings.
    pub fn config(&self) -> &PhysicsConfig {
        &self.config
    }

    /// Number of robots.
    pub fn robots(&self) -> usize {
        self.bodies.len()
    }

    /// Wall rectangles (static colliders).
    pub fn wall_count(&self) -> usize {
        self.walls.len()
    }

    /// Robot `i`'s position (m).
    pub fn position(&self, i: usize) -> [f64; 2] {
        let t = self.world.bodies[self.bodies[i]].translation();
        [f64::from(t.x), f64::from(t.y)]
    }

    /// Robot `i`'s speed (m/s).
    pub fn speed(&self, i: usize) -> f64 {
        f64::from(self.world.bodies[self.bodies[i]].linvel().length())
    }

    /// Robot `i`'s current wheel speeds (rad/s).
    pub fn wheel_speeds(&self, i: usize) -> WheelSpeeds {
        self.wheels[i]
    }

    /// Distance each robot has driven (m).
    pub fn driven_m(&self) -> &[f64] {
        &self.driven_m
    }

    /// Simulated time (s).
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Wall-clock seconds spent in [`Self::drive`] (for speed figures only).
    pub fn wall_s(&self) -> f64 {
        self.wall_s
    }

    /// Contacts and near misses so far.
    pub fn counts(&self) -> ContactCounts {
        self.counts
    }

    /// One physics step: every robot tracks its target (None: brakes to a stop).
    pub fn step(&mut self, targets: &[Option<[f64; 2]>]) {
        let dt = self.config.dt_s;
        let m = self.config.mecanum;
        let before: Vec<[f64; 2]> = (0..self.robots()).map(|i| self.position(i)).collect();
        let speeds: Vec<f64> = (0..self.robots()).map(|i| self.speed(i)).collect();
        for (i, target) in targets.iter().enumerate() {
            let p = before[i];
            let wanted = match target {
                Some(t) => {
                    let (ex, ey) = (t[0] - p[0], t[1] - p[1]);
                    let d = ex.hypot(ey);
                    // A wheel turns (|ux| + |uy|) / r per m/s along the unit direction u, so
                    // diagonal motion is slower: fast enough to arrive, slow enough to stop
                    // within that direction's acceleration limit.
                    let per_m = if d > 1e-9 {
                        (ex.abs() + ey.abs()) / d
                    } else {
                        1.0
                    };
                    let v = (self.config.gain * d)
                        .min((2.0 * 0.8 * m.max_accel_m_s2() / per_m * d).sqrt())
                        .min(m.max_speed_m_s() / per_m);
                    let (ux, uy) = if d > 1e-9 {
                        (ex / d, ey / d)
                    } else {
                        (0.0, 0.0)
                    };
                    // Room to brake: this robot's stopping distance twice over (the other
                    // may be coming the opposite way).
                    let speed = speeds[i];
                    let braking = speed * speed / (m.max_accel_m_s2() / per_m);
                    let blocked = self.config.yield_m.is_some_and(|gap| {
                        let gap = gap + braking;
                        before.iter().enumerate().any(|(j, q)| {
                            let (rx, ry) = (q[0] - p[0], q[1] - p[1]);
                            j != i && rx.hypot(ry) < gap && rx * ux + ry * uy > 0.0
                        })
                    });
                    if blocked {
                        Vector3::zeros()
                    } else {
                        Vector3::new(ux * v, uy * v, 0.0)
                    }
                }
                None => Vector3::zeros(),
            };
            let wheels = m.limit(&m.wheel_speeds(&wanted), &self.wheels[i], dt);
            self.wheels[i] = wheels;
            let twist = m.twist(&wheels);
            let body = &mut self.world.bodies[self.bodies[i]];
            body.set_linvel(Vector::new(twist[0] as Real, twist[1] as Real), true);
        }
        self.world.step();
        self.time_s += dt;
        for (i, b) in before.iter().enumerate() {
            let p = self.position(i);
            self.driven_m[i] += (p[0] - b[0]).hypot(p[1] - b[1]);
        }
        self.count_contacts();
    }

    fn count_contacts(&mut self) {
        let mut touching = BTreeSet::new();
        for pair in self.world.narrow_phase.contact_pairs() {
            if !pair.has_any_active_contact() {
                continue;
            }
            let a = self.world.colliders[pair.collider1].user_data;
            let b = self.world.colliders[pair.collider2].user_data;
            if a == 0 && b == 0 {
                continue;
            }
            let key = (a.min(b) as u32, a.max(b) as u32);
            if touching.insert(key) && !self.touching.contains(&key) {
                if key.0 == 0 {
                    self.counts.wall_contacts += 1;
                } else {
                    self.counts.collisions += 1;
                }
            }
        }
        self.touching = touching;
        let n = self.robots();
        let mut near = BTreeSet::new();
        for i in 0..n {
            for j in i + 1..n {
                let (a, b) = (self.position(i), self.position(j));
                if (a[0] - b[0]).hypot(a[1] - b[1]) < self.config.safety_m {
                    near.insert((i, j));
                    if !self.near.contains(&(i, j)) {
                        self.counts.near_misses += 1;
                    }
                }
            }
        }
        self.near = near;
    }

    /// Drives every robot to its waypoint (m) at once. A robot that arrives brakes and waits;
    /// one that has not arrived within twice the time a free straight hop needs plus 2 s is
    /// blocked and stops where it is. Returns once every robot has arrived or given up.
    pub fn drive(&mut self, waypoints: &[[f64; 2]]) -> HopOutcome {
        let clock = std::time::Instant::now();
        let n = self.robots();
        let m = self.config.mecanum;
        let start = self.time_s;
        let limits: Vec<f64> = (0..n)
            .map(|i| {
                let p = self.position(i);
                let d = (waypoints[i][0] - p[0]).hypot(waypoints[i][1] - p[1]);
                2.0 * (d / m.max_speed_m_s() + m.max_speed_m_s() / m.max_accel_m_s2()) + 2.0
            })
            .collect();
        let mut state: Vec<Option<bool>> = vec![None; n]; // Some(reached)
        while state.iter().any(Option::is_none) {
            let elapsed = self.time_s - start;
            for i in 0..n {
                if state[i].is_some() {
                    continue;
                }
                let p = self.position(i);
                let d = (waypoints[i][0] - p[0]).hypot(waypoints[i][1] - p[1]);
                if d <= self.config.tolerance_m && self.speed(i) < 0.1 {
                    state[i] = Some(true);
                } else if elapsed > limits[i] {
                    state[i] = Some(false);
                }
            }
            if state.iter().all(Option::is_some) {
                break;
            }
            let targets: Vec<Option<[f64; 2]>> = (0..n)
                .map(|i| state[i].is_none().then_some(waypoints[i]))
                .collect();
            self.step(&targets);
        }
        // Settle: brake every robot to rest (at most one second).
        for _ in 0..(1.0 / self.config.dt_s).ceil() as usize {
            if (0..n).all(|i| self.wheels[i].amax() < 1e-6) {
                break;
            }
            self.step(&vec![None; n]);
        }
        self.wall_s += clock.elapsed().as_secs_f64();
        HopOutcome {
            reached: state.into_iter().map(|s| s == Some(true)).collect(),
            duration_s: self.time_s - start,
        }
    }
}

impl Clone for RobotWorld {
    /// A new world with the same walls, robots at the same positions and wheel speeds, and the
    /// same counters (rapier's solver caches start afresh).
    fn clone(&self) -> Self {
        let starts: Vec<[f64; 2]> = (0..self.robots()).map(|i| self.position(i)).collect();
        let mut copy = Self::from_parts(self.walls.clone(), &starts, self.config);
        for i in 0..self.robots() {
            let v = self.world.bodies[self.bodies[i]].linvel();
            copy.world.bodies[copy.bodies[i]].set_linvel(v, true);
        }
        copy.wheels.clone_from(&self.wheels);
        copy.driven_m.clone_from(&self.driven_m);
        copy.time_s = self.time_s;
        copy.touching.clone_from(&self.touching);
        copy.near.clone_from(&self.near);
        copy.counts = self.counts;
        copy.wall_s = self.wall_s;
        copy
    }
}

impl std::fmt::Debug for RobotWorld {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RobotWorld")
            .field("robots", &self.robots())
            .field("walls", &self.walls.len())
            .field("time_s", &self.time_s)
            .field("counts", &self.counts)
            .finish()
    }
}
