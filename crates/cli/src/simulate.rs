//! `magswarm simulate route|rotation|phone`: the paper's tests with known
//! truth, and the route as a phone in a dashboard holder records it.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

/// Which test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TestArg {
    /// The 22 km Montreal drive with two distorted sections.
    Route,
    /// The 360-degree flat turn, then rotation about all three axes.
    Rotation,
    /// The route's drive as a phone in a dashboard holder records it (uT, 1 Hz position-only GPS).
    Phone,
}

impl From<TestArg> for sim::Test {
    fn from(t: TestArg) -> sim::Test {
        match t {
            TestArg::Route => sim::Test::Route,
            TestArg::Rotation => sim::Test::Rotation,
            TestArg::Phone => sim::Test::Phone,
        }
    }
}

/// Arguments of `magswarm simulate`.
#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// The test to simulate.
    #[arg(value_enum)]
    pub test: TestArg,
    /// Seed of the sensor errors, noise and path.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The simulated log (CSV; gauss, or microtesla for `phone`; `-` for stdout).
    #[arg(long, short)]
    pub output: PathBuf,
    /// Write the true calibration parameters and the test's shape (JSON).
    #[arg(long)]
    pub truth: Option<PathBuf>,
    /// A hard-iron jump at this `t_s`, seconds (with --jump; the truth records it).
    #[arg(long, requires = "jump")]
    pub jump_at_s: Option<f64>,
    /// The jump's change of the bias, `x,y,z` in the log's unit (gauss; uT for `phone`).
    #[arg(
        long,
        value_delimiter = ',',
        num_args = 1,
        requires = "jump_at_s",
        allow_hyphen_values = true
    )]
    pub jump: Option<Vec<f64>>,
    /// The log's rate, Hz (a phone app's 1 or 10 Hz export: every k-th
    /// sensor row kept); a divisor of the sensor's 50 Hz and a multiple of the
    /// GPS rate.
    #[arg(long)]
    pub rate_hz: Option<f64>,
    /// The hard-iron bias, `x,y,z` in the log's unit (gauss; uT for
    /// `phone`), instead of the seed's draw.
    #[arg(long, value_delimiter = ',', num_args = 1, allow_hyphen_values = true)]
    pub hard_iron: Option<Vec<f64>>,
}

/// Opens `path` for writing; `-` is stdout.
pub fn create(path: &Path) -> Result<Box<dyn Write>> {
    if path == Path::new("-") {
        return Ok(Box::new(BufWriter::new(std::io::stdout().lock())));
    }
    let file = File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    Ok(Box::new(BufWriter::new(file)))
}

/// Writes a simulation's log and, optionally, its truth.
pub fn write(simulation: &sim::Simulation, output: &Path, truth: Option<&Path>) -> Result<()> {
    let mut w = create(output)?;
    simulation
        .write_csv(&mut w)
        .with_context(|| format!("writing {}", output.display()))?;
    w.flush()
        .with_context(|| format!("writing {}", output.display()))?;
    if let Some(path) = truth {
        let mut w = create(path)?;
        simulation
            .write_truth(&mut w)
            .with_context(|| format!("writing {}", path.display()))?;
        w.flush()
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

/// Runs `magswarm simulate`.
pub fn run(args: &SimulateArgs) -> Result<u8> {
    let jump = match (args.jump_at_s, &args.jump) {
        (Some(at_s), Some(d)) => {
            let delta_bias: [f64; 3] = d.as_slice().try_into().map_err(|_| {
                anyhow::anyhow!(
                    "--jump takes three numbers x,y,z (got {}); e.g. --jump 0.1,0,0",
                    d.len()
                )
            })?;
            if !at_s.is_finite() || delta_bias.iter().any(|v| !v.is_finite()) {
                anyhow::bail!("--jump-at-s and --jump must be finite numbers, e.g. --jump-at-s 300 --jump 0.1,0,0");
            }
            Some(sim::Jump { at_s, delta_bias })
        }
        _ => None,
    };
    let hard_iron = match &args.hard_iron {
        Some(b) => Some(<[f64; 3]>::try_from(b.as_slice()).map_err(|_| {
            anyhow::anyhow!(
                "--hard-iron takes three numbers x,y,z (got {}); e.g. --hard-iron 1500,-800,2400",
                b.len()
            )
        })?),
        None => None,
    };
    let options = sim::Options {
        jump,
        rate_hz: args.rate_hz,
        hard_iron,
        ..Default::default()
    };
    let simulation = sim::simulate_with(args.test.into(), args.seed, &options)?;
    write(&simulation, &args.output, args.truth.as_deref())?;
    eprintln!(
        "magswarm: simulated {} (seed {}): {} rows, {:.0} s, {:.1} km",
        simulation.truth.test.name(),
        args.seed,
        simulation.rows.len(),
        simulation.truth.duration_s,
        simulation.truth.distance_m / 1000.0
    );
    Ok(0)
}
