//! Particle swarm optimization: the paper's standard (eq. 5-6) and improved
//! (eq. 7-8) update rules, generic over the dimension, seeded and
//! allocation-free.
//!
//! The swarm keeps its particles in structure-of-arrays form (one array per
//! dimension, particles side by side) so that the update, the random numbers
//! and a batch objective ([`Objective::eval_batch`]) vectorise. Nothing is
//! allocated on the heap: a [`Swarm`] is a plain value holding up to
//! [`MAX_PARTICLES`] particles (the only allocation is std's one-time CPU
//! feature detection at the first run in a process). The run is compiled for
//! AVX-512, AVX2 and portable code and picks the best the CPU has; every path
//! gives the same bits.
//!
//! ```
//! use swarm::{Bounds, Settings, Swarm};
//!
//! let bounds = Bounds::new([-5.0; 2], [5.0; 2])?;
//! let mut swarm = Swarm::new(Settings::default(), bounds, 42)?;
//! let out = swarm.minimize(&|x: &[f64; 2]| (x[0] - 1.0).powi(2) + (x[1] + 2.0).powi(2));
//! assert!(out.best_fitness < 1e-3);
//! assert!((out.best_position[0] - 1.0).abs() < 0.05);
//! # Ok::<(), swarm::SwarmError>(())
//! ```
//!
//! Where things are (every public item is re-exported here):
//!
//! | module | what it holds |
//! |---|---|
//! | `problem` | [`Objective`], what is minimised, and [`Batch`], the positions it reads |
//! | `settings` | [`Settings`] with the paper's presets, [`Rule`], [`Boundary`], [`Stall`], [`Bounds`], [`SwarmError`] |
//! | `observer` | [`Observer`], called every iteration, and the run's [`Outcome`] and [`Termination`] |
//! | `state` | [`Swarm`]: the particles, eq. 3-4 initialisation, warm starts and the iteration loop |
//! | `kernel` | the velocity and position update, eq. 5-6 and 7-8, fused with the boundary rule |
//! | `dispatch` | run-time CPU feature selection; the only module with `unsafe` |
//! | `rng` | Xoshiro256++ in 8 interleaved streams, the same numbers on every path |
#![deny(unsafe_code)]

mod dispatch;
mod kernel;
mod observer;
mod problem;
mod rng;
mod settings;
mod state;

pub use observer::{Observer, Outcome, Termination};
pub use problem::{Batch, Objective};
pub use rng::SplitMix64;
pub use settings::{Boundary, Bounds, Rule, Settings, Stall, SwarmError};
pub use state::{Swarm, MAX_PARTICLES};
