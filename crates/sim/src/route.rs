//! The route test: a drive through Montreal on 2015-05-25 from 14:00:00Z.
//!
//! The path is a fixed sequence of legs (a turn, then a straight): city
//! blocks on Montreal's grid (rotated 35 degrees from true north) with traffic
//! lights, a cloverleaf on-ramp (a 270-degree loop), highway with viaducts
//! and wide curves, the Ville-Marie tunnel (no GPS inside; the two disturbed
//! sections `1` and `2`), a 270-degree off-ramp loop, more highway, and city
//! blocks to a stop. Headings cover the compass. The speed follows the legs'
//! limits (50, 80, 90 km/h, a slow traffic wave on the highway) and the
//! curvature (lateral acceleration at most 2.5 m/s^2 in town, 2 on ramps and
//! highway), with accelerations of up to 1.8 m/s^2 (less at speed) and
//! braking at 2 m/s^2. The seed changes the sensor, the noises and the
//! disturbances, not the path.
//!
//! Roll and pitch: road grade (gentle undulation, viaducts, the tunnel dip),
//! a 0.6-degree crossfall, banked highway curves (up to 4 degrees), and the
//! body's response to the vehicle's accelerations (pitch 0.25 deg per m/s^2,
//! nose up when accelerating; roll 0.45 deg per m/s^2, outward in turns),
//! low-pass filtered (0.4 s).

use core::f64::consts::PI;

use crate::linalg::{self, Vec3};
use crate::rng::{Rng, Stream};
use crate::sensor::LSM303DLHC;
use crate::{
    assemble, time, Device, Fix, Options, Position, Scenario, SimError, Simulation, State, Test,
    STANDARD_GRAVITY_MPS2,
};

/// Start of the drive: downtown Montreal.
pub(crate) const ORIGIN: Position = Position {
    lat_deg: 45.5017,
    lon_deg: -73.5673,
    height_m: 20.0,
};
/// Montreal's street "north", degrees from true north.
const GRID_NORTH_DEG: f64 = 325.0;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Zone {
    City,
    Highway,
    Tunnel,
}

/// A turn (signed degrees, positive to the right) on an arc of `radius_m`,
/// then a straight; the leg's speed limit and zone; an optional stop at its
/// end (`dwell_s`); a height feature over the whole leg (`relief_m`: a
/// raised-cosine viaduct when positive, a dip when negative).
#[derive(Debug, Clone, Copy)]
struct Leg {
    turn_deg: f64,
    radius_m: f64,
    straight_m: f64,
    speed_mps: f64,
    zone: Zone,
    dwell_s: f64,
    relief_m: f64,
}

const CITY_MPS: f64 = 13.9; // 50 km/h
const RAMP_MPS: f64 = 16.7; // 60 km/h
const TUNNEL_MPS: f64 = 22.2; // 80 km/h
const HIGHWAY_MPS: f64 = 25.0; // 90 km/h
const BLOCK_TURN_M: f64 = 12.0;

const fn leg(turn_deg: f64, radius_m: f64, straight_m: f64, speed_mps: f64, zone: Zone) -> Leg {
    Leg {
        turn_deg,
        radius_m,
        straight_m,
        speed_mps,
        zone,
        dwell_s: 0.0,
        relief_m: 0.0,
    }
}

const fn city(turn_deg: f64, straight_m: f64, dwell_s: f64) -> Leg {
    Leg {
        dwell_s,
        ..leg(turn_deg, BLOCK_TURN_M, straight_m, CITY_MPS, Zone::City)
    }
}

const fn highway(turn_deg: f64, radius_m: f64, straight_m: f64, relief_m: f64) -> Leg {
    Leg {
        relief_m,
        ..leg(turn_deg, radius_m, straight_m, HIGHWAY_MPS, Zone::Highway)
    }
}

/// The drive, starting on the grid heading 325 degrees (true).
const LEGS: [Leg; 19] = [
    city(0.0, 300.0, 10.0),  // 325
    city(90.0, 450.0, 0.0),  // 55
    city(90.0, 300.0, 15.0), // 145
    city(-90.0, 200.0, 0.0), // 55
    city(-90.0, 350.0, 8.0), // 325
    city(90.0, 400.0, 0.0),  // 55
    // on-ramp: a cloverleaf loop sweeps every heading
    leg(270.0, 70.0, 200.0, RAMP_MPS, Zone::Highway), // 325
    highway(45.0, 900.0, 1500.0, 8.0),                // 10, viaduct
    highway(90.0, 600.0, 3300.0, 10.0),               // 100, viaduct
    highway(50.0, 800.0, 1000.0, 0.0),                // 150
    highway(50.0, 800.0, 800.0, 0.0),                 // 200
    Leg {
        relief_m: -16.0,
        ..leg(20.0, 1500.0, 3000.0, TUNNEL_MPS, Zone::Tunnel)
    }, // 220, Ville-Marie tunnel
    highway(0.0, 1.0, 800.0, 0.0),                    // 220
    leg(-270.0, 60.0, 300.0, RAMP_MPS, Zone::Highway), // 310, off-ramp loop
    highway(-20.0, 900.0, 3200.0, 6.0),               // 290
    leg(-55.0, 40.0, 300.0, CITY_MPS, Zone::City),    // 235
    city(-90.0, 300.0, 12.0),                         // 145
    city(-90.0, 250.0, 0.0),                          // 55
    city(-90.0, 200.0, 0.0),                          // 325, stop at the end
];

/// Lateral acceleration limits, m/s^2.
const LATERAL_CITY_MPS2: f64 = 2.5;
const LATERAL_ROAD_MPS2: f64 = 2.0;
/// Longitudinal limits, m/s^2: acceleration `A0 - A1 v`, braking.
const ACCEL_A0_MPS2: f64 = 1.8;
const ACCEL_A1_PER_S: f64 = 0.04;
const BRAKE_MPS2: f64 = 2.0;
/// Rest before moving off and after arriving, seconds.
const START_REST_S: f64 = 5.0;
const END_REST_S: f64 = 5.0;
/// Speed-profile grid step, metres.
const DS_M: f64 = 0.5;

/// Attitude model.
const CROWN_ROLL_DEG: f64 = 0.6;
const MAX_BANK_DEG: f64 = 4.0;
const PITCH_PER_ACCEL_DEG: f64 = 0.25;
const ROLL_PER_LATERAL_DEG: f64 = 0.45;
const BODY_LAG_S: f64 = 0.4;
/// Gentle road undulation: (amplitude m, wavelength m, phase rad).
const UNDULATION: [(f64, f64, f64); 3] = [(1.8, 700.0, 0.4), (1.2, 310.0, 1.3), (3.0, 2300.0, 0.0)];

/// GPS: fixes every 10th row (5 Hz); Gauss-Markov position error.
const GPS_EVERY_ROWS: usize = 10;
const GPS_HORIZONTAL_STD_M: f64 = 1.5;
const GPS_VERTICAL_STD_M: f64 = 3.0;
const GPS_CORRELATION_S: f64 = 20.0;
const GPS_SPEED_STD_MPS: f64 = 0.05;
const GPS_COURSE_STD_DEG: f64 = 0.3;
const GPS_COURSE_MIN_SPEED_MPS: f64 = 1.0;
/// Accelerometer vibration grows with speed: std = base + this * v.
const VIBRATION_PER_SPEED: f64 = 0.01;

/// The tunnel disturbances: lead-in after entering, duration, gap, peak.
const SECTION_LEAD_S: (f64, f64) = (6.0, 10.0);
const SECTION_DURATION_S: (f64, f64) = (32.0, 52.0);
const SECTION_GAP_S: (f64, f64) = (12.0, 20.0);
const DISTURBANCE_FLOOR_GAUSS: f64 = 0.05;
const DISTURBANCE_PEAK_GAUSS: (f64, f64) = (0.2, 0.3);
pub(crate) const SECTION_LABELS: [&str; 2] = ["1", "2"];

#[derive(Debug, Clone, Copy)]
struct Element {
    s0: f64,
    len: f64,
    e0: f64,
    n0: f64,
    psi0: f64,
    kappa: f64,
    zone: Zone,
    speed_mps: f64,
}

impl Element {
    /// East, north (m) and heading (rad) at path distance `s`.
    fn pose(&self, s: f64) -> (f64, f64, f64) {
        let d = (s - self.s0).clamp(0.0, self.len);
        if self.kappa == 0.0 {
            let (sp, cp) = libm::sincos(self.psi0);
            (self.e0 + d * sp, self.n0 + d * cp, self.psi0)
        } else {
            let psi = self.psi0 + self.kappa * d;
            let (s1, c1) = libm::sincos(psi);
            let (s0, c0) = libm::sincos(self.psi0);
            (
                self.e0 - (c1 - c0) / self.kappa,
                self.n0 + (s1 - s0) / self.kappa,
                psi,
            )
        }
    }

    fn lateral_limit_mps2(&self) -> f64 {
        match self.zone {
            Zone::City => LATERAL_CITY_MPS2,
            Zone::Highway | Zone::Tunnel => LATERAL_ROAD_MPS2,
        }
    }

    /// Superelevation of highway curves: about half the lateral acceleration
    /// at the leg's speed, at most 4 degrees; none at city corners.
    fn bank_rad(&self) -> f64 {
        if self.zone == Zone::City || self.kappa == 0.0 {
            return 0.0;
        }
        let lateral = self.speed_mps * self.speed_mps * self.kappa.abs() / STANDARD_GRAVITY_MPS2;
        let bank = (0.5 * libm::atan(lateral)).min(MAX_BANK_DEG.to_radians());
        bank * self.kappa.signum()
    }
}

#[derive(Debug, Clone, Copy)]
struct Relief {
    s0: f64,
    len: f64,
    amp: f64,
}

/// The path: horizontal arcs and straights by horizontal distance `s`.
pub(crate) struct Path {
    elements: Vec<Element>,
    reliefs: Vec<Relief>,
    stops: Vec<(f64, f64)>,
    pub(crate) length_m: f64,
}

impl Path {
    pub(crate) fn build() -> Path {
        let (mut s, mut e, mut n) = (0.0, 0.0, 0.0);
        let mut psi = GRID_NORTH_DEG.to_radians();
        let mut elements = Vec::new();
        let mut reliefs = Vec::new();
        let mut stops = Vec::new();
        for leg in LEGS {
            let start = s;
            let turn = leg.turn_deg.to_radians();
            let parts = [
                (leg.radius_m * turn.abs(), turn.signum() / leg.radius_m),
                (leg.straight_m, 0.0),
            ];
            for (len, kappa) in parts {
                if len <= 0.0 {
                    continue;
                }
                let el = Element {
                    s0: s,
                    len,
                    e0: e,
                    n0: n,
                    psi0: psi,
                    kappa,
                    zone: leg.zone,
                    speed_mps: leg.speed_mps,
                };
                (e, n, psi) = el.pose(s + len);
                s += len;
                elements.push(el);
            }
            if leg.relief_m != 0.0 {
                reliefs.push(Relief {
                    s0: start,
                    len: s - start,
                    amp: leg.relief_m,
                });
            }
            if leg.dwell_s > 0.0 {
                stops.push((s, leg.dwell_s));
            }
        }
        Path {
            elements,
            reliefs,
            stops,
            length_m: s,
        }
    }

    fn element_at(&self, s: f64) -> &Element {
        let k = self.elements.partition_point(|el| el.s0 <= s);
        &self.elements[k.saturating_sub(1)]
    }

    /// Road height above the start (m) and its first and second derivatives
    /// along `s`.
    fn height(&self, s: f64) -> (f64, f64, f64) {
        let (mut h, mut h1, mut h2) = (0.0, 0.0, 0.0);
        for (a, wavelength, phase) in UNDULATION {
            let k = 2.0 * PI / wavelength;
            let (sn, cs) = libm::sincos(k * s + phase);
            h += a * sn;
            h1 += a * k * cs;
            h2 -= a * k * k * sn;
        }
        for r in &self.reliefs {
            if s >= r.s0 && s <= r.s0 + r.len {
                let w = 2.0 * PI / r.len;
                let (sn, cs) = libm::sincos(w * (s - r.s0));
                h += 0.5 * r.amp * (1.0 - cs);
                h1 += 0.5 * r.amp * w * sn;
                h2 += 0.5 * r.amp * w * w * cs;
            }
        }
        (h, h1, h2)
    }

    /// Slow traffic wave on the highway: 94 to 100 % of the limit.
    fn speed_limit_mps(&self, s: f64) -> f64 {
        let el = self.element_at(s);
        let mut v = el.speed_mps;
        if el.zone != Zone::City {
            v *= 1.0 - 0.03 * (1.0 + libm::sin(2.0 * PI * s / 1900.0));
        }
        if el.kappa != 0.0 {
            v = v.min(libm::sqrt(el.lateral_limit_mps2() / el.kappa.abs()));
        }
        v
    }
}

/// Speed along a grid of `s`, with the arrival and departure times of every
/// node (they differ at stops).
pub(crate) struct Profile {
    v: Vec<f64>,
    t_arrive: Vec<f64>,
    t_depart: Vec<f64>,
}

impl Profile {
    pub(crate) fn new(path: &Path) -> Profile {
        let nodes = (path.length_m / DS_M).floor() as usize + 1;
        let mut vmax: Vec<f64> = (0..nodes)
            .map(|i| path.speed_limit_mps(i as f64 * DS_M))
            .collect();
        let mut dwell = vec![0.0; nodes];
        dwell[0] = START_REST_S;
        dwell[nodes - 1] = END_REST_S;
        vmax[0] = 0.0;
        vmax[nodes - 1] = 0.0;
        for &(s, d) in &path.stops {
            let k = ((s / DS_M).round() as usize).min(nodes - 1);
            vmax[k] = 0.0;
            dwell[k] = dwell[k].max(d);
        }
        let mut v = vmax.clone();
        for i in 0..nodes - 1 {
            let a = ACCEL_A0_MPS2 - ACCEL_A1_PER_S * v[i];
            v[i + 1] = v[i + 1].min(libm::sqrt(v[i] * v[i] + 2.0 * a * DS_M));
        }
        for i in (0..nodes - 1).rev() {
            v[i] = v[i].min(libm::sqrt(v[i + 1] * v[i + 1] + 2.0 * BRAKE_MPS2 * DS_M));
        }
        let mut t_arrive = vec![0.0; nodes];
        let mut t_depart = vec![0.0; nodes];
        for i in 0..nodes {
            if i > 0 {
                // constant acceleration over the cell; stops are never adjacent
                let mean = 0.5 * (v[i - 1] + v[i]);
                t_arrive[i] = t_depart[i - 1] + DS_M / mean.max(1e-6);
            }
            t_depart[i] = t_arrive[i] + dwell[i];
        }
        Profile {
            v,
            t_arrive,
            t_depart,
        }
    }

    pub(crate) fn duration_s(&self) -> f64 {
        self.t_depart.last().copied().unwrap_or(0.0)
    }

    /// Distance, speed and along-track acceleration at time `t`; `cursor`
    /// remembers the node, so calls must come in increasing `t`.
    pub(crate) fn at(&self, cursor: &mut usize, t: f64) -> (f64, f64, f64) {
        let last = self.v.len() - 1;
        while *cursor < last && t >= self.t_arrive[*cursor + 1] {
            *cursor += 1;
        }
        let j = *cursor;
        let s_j = j as f64 * DS_M;
        if j == last || t < self.t_depart[j] {
            return (s_j, self.v[j], 0.0);
        }
        let (v0, v1) = (self.v[j], self.v[j + 1]);
        let a = (v1 * v1 - v0 * v0) / (2.0 * DS_M);
        let tau = t - self.t_depart[j];
        let s = s_j + v0 * tau + 0.5 * a * tau * tau;
        (s.min(s_j + DS_M), (v0 + a * tau).max(0.0), a)
    }
}

/// WGS84 radii of curvature (meridian, prime vertical) at latitude `lat`.
fn radii_m(lat_rad: f64) -> (f64, f64) {
    const A: f64 = 6_378_137.0;
    const E2: f64 = 6.694_379_990_14e-3;
    let s = libm::sin(lat_rad);
    let w2 = 1.0 - E2 * s * s;
    (A * (1.0 - E2) / (w2 * libm::sqrt(w2)), A / libm::sqrt(w2))
}

/// East, north, up offsets (m) from [`ORIGIN`] to a geodetic position.
fn to_geodetic(east_m: f64, north_m: f64, up_m: f64) -> Position {
    let lat0 = ORIGIN.lat_deg.to_radians();
    let (m, n) = radii_m(lat0);
    let h = ORIGIN.height_m + up_m;
    Position {
        lat_deg: ORIGIN.lat_deg + (north_m / (m + h)).to_degrees(),
        lon_deg: ORIGIN.lon_deg + (east_m / ((n + h) * libm::cos(lat0))).to_degrees(),
        height_m: h,
    }
}

/// One disturbed section: a field fixed in the world (NED), its strength
/// rising from 0.05 G at the ends to its peak and back with a slower
/// modulation on top, its direction turning in a plane (driving past cables).
struct Disturbance {
    label: &'static str,
    start_row: usize,
    rows: usize,
    peak_gauss: f64,
    u0: Vec3,
    u1: Vec3,
    turn_period_s: f64,
    wave_period_s: f64,
    phase: f64,
}

impl Disturbance {
    fn at(&self, tau: f64) -> Vec3 {
        let length = self.rows as f64 / LSM303DLHC.rate_hz;
        let bump = libm::sin(PI * tau / length);
        let wave = 0.75 + 0.25 * libm::cos(2.0 * PI * tau / self.wave_period_s + self.phase);
        let magnitude = DISTURBANCE_FLOOR_GAUSS
            + (self.peak_gauss - DISTURBANCE_FLOOR_GAUSS) * bump * bump * wave;
        let (s, c) = libm::sincos(2.0 * PI * tau / self.turn_period_s);
        [0, 1, 2].map(|j| magnitude * (c * self.u0[j] + s * self.u1[j]))
    }
}

/// Two random orthogonal unit vectors (Gram-Schmidt on Gaussian draws).
fn orthonormal_pair(rng: &mut Rng) -> (Vec3, Vec3) {
    loop {
        let a = [rng.normal(), rng.normal(), rng.normal()];
        let b = [rng.normal(), rng.normal(), rng.normal()];
        let na = linalg::norm(a);
        if na < 1e-3 {
            continue;
        }
        let u0 = linalg::scale(a, 1.0 / na);
        let along = b[0] * u0[0] + b[1] * u0[1] + b[2] * u0[2];
        let perp = linalg::add(b, linalg::scale(u0, -along));
        let np = linalg::norm(perp);
        if np > 1e-3 {
            return (u0, linalg::scale(perp, 1.0 / np));
        }
    }
}

/// Two sections in the tunnel (rows `tunnel.0..tunnel.1`).
fn place_sections(rng: &mut Rng, tunnel: (usize, usize)) -> Vec<Disturbance> {
    let rate = LSM303DLHC.rate_hz;
    let rows = |s: f64| (s * rate).round() as usize;
    let mut start = tunnel.0 + rows(rng.range(SECTION_LEAD_S.0, SECTION_LEAD_S.1));
    let mut out = Vec::new();
    for label in SECTION_LABELS {
        let n = rows(rng.range(SECTION_DURATION_S.0, SECTION_DURATION_S.1));
        let (u0, u1) = orthonormal_pair(rng);
        out.push(Disturbance {
            label,
            start_row: start,
            rows: n.min(tunnel.1.saturating_sub(start)),
            peak_gauss: rng.range(DISTURBANCE_PEAK_GAUSS.0, DISTURBANCE_PEAK_GAUSS.1),
            u0,
            u1,
            turn_period_s: rng.range(8.0, 20.0),
            wave_period_s: rng.range(6.0, 15.0),
            phase: rng.range(0.0, 2.0 * PI),
        });
        start += n + rows(rng.range(SECTION_GAP_S.0, SECTION_GAP_S.1));
    }
    out
}

/// How the GPS receiver reports: its rate, and a position error that is
/// mostly slow (first-order Gauss-Markov, the receiver's own filter) plus a
/// little white noise.
#[derive(Debug, Clone, Copy)]
pub(crate) struct GpsModel {
    /// One fix every this many rows.
    pub every_rows: usize,
    /// Standard deviation of the slow error, horizontal and vertical, metres.
    pub slow_std_m: (f64, f64),
    /// Correlation time of the slow error, seconds.
    pub correlation_s: f64,
    /// White noise on each fix, horizontal and vertical, metres.
    pub white_std_m: (f64, f64),
    /// The slow error is smooth (a second-order, critically damped
    /// Gauss-Markov process: the output of a receiver's own filter, whose
    /// error drifts without jumping from fix to fix) rather than first order.
    pub smooth: bool,
}

/// The route's receiver: 5 Hz, 1.5 m / 3 m with 20 s correlation, no white part.
const ROUTE_GPS: GpsModel = GpsModel {
    every_rows: GPS_EVERY_ROWS,
    slow_std_m: (GPS_HORIZONTAL_STD_M, GPS_VERTICAL_STD_M),
    correlation_s: GPS_CORRELATION_S,
    white_std_m: (0.0, 0.0),
    smooth: false,
};

/// The drive: the vehicle's state at every 50 Hz row (its attitude, the
/// specific force, the fixes of `gps`, the disturbed sections of `seed`).
pub(crate) struct Drive {
    pub states: Vec<State>,
    pub length_m: f64,
    pub start: Position,
}

pub(crate) fn drive(seed: u64, gps: GpsModel) -> Drive {
    let path = Path::build();
    let profile = Profile::new(&path);
    let spec = LSM303DLHC;
    let dt = 1.0 / spec.rate_hz;
    let n_rows = (profile.duration_s() * spec.rate_hz).floor() as usize + 1;
    let mut gps_rng = Rng::new(seed, Stream::Gps);
    let gps_step = gps.every_rows as f64 * dt;
    let alpha = libm::exp(-gps_step / gps.correlation_s);
    let kick = libm::sqrt(1.0 - alpha * alpha);
    let (h_std, v_std) = gps.slow_std_m;
    let mut gps_err = [
        h_std * gps_rng.normal(),
        h_std * gps_rng.normal(),
        v_std * gps_rng.normal(),
    ];
    // The smooth error's rate, started from its stationary spread (omega sigma).
    let omega = 1.0 / gps.correlation_s;
    let mut gps_err_rate = [0.0; 3];
    if gps.smooth {
        for (rate, std) in gps_err_rate.iter_mut().zip([h_std, h_std, v_std]) {
            *rate = omega * std * gps_rng.normal();
        }
    }
    let lag = dt / (BODY_LAG_S + dt);
    let (mut roll_body, mut pitch_body) = (CROWN_ROLL_DEG.to_radians(), 0.0);
    let mut cursor = 0;
    let mut states = Vec::with_capacity(n_rows);
    let mut tunnel: Option<(usize, usize)> = None;
    for i in 0..n_rows {
        let t = i as f64 * dt;
        let (s, v, a) = profile.at(&mut cursor, t);
        let el = path.element_at(s);
        let (east, north, psi) = el.pose(s);
        let (h, h1, h2) = path.height(s);
        let kappa = el.kappa;
        let (sp, cp) = libm::sincos(psi);
        // NED acceleration of a point moving at horizontal speed v along the
        // path: along-track v' (cos psi, sin psi, -h'), turning v^2 kappa,
        // and the vertical curvature of the road v^2 h''.
        let acc = [
            a * cp - v * v * kappa * sp,
            a * sp + v * v * kappa * cp,
            -a * h1 - v * v * h2,
        ];
        let lateral = v * v * kappa;
        let roll_target = CROWN_ROLL_DEG.to_radians() + el.bank_rad()
            - (ROLL_PER_LATERAL_DEG * lateral).to_radians();
        let pitch_target = (PITCH_PER_ACCEL_DEG * a).to_radians();
        roll_body += lag * (roll_target - roll_body);
        pitch_body += lag * (pitch_target - pitch_body);
        let pitch = libm::atan(h1) + pitch_body;

        let position = to_geodetic(east, north, h);
        if el.zone == Zone::Tunnel {
            tunnel = Some(tunnel.map_or((i, i + 1), |(a, _)| (a, i + 1)));
        }
        let fix = if i % gps.every_rows == 0 {
            if gps.smooth {
                // x'' = -2 w x' - w^2 x + noise of density 4 w^3 sigma^2
                // (stationary spread sigma), in 0.1 s steps.
                const SUBSTEPS: usize = 10;
                let h = gps_step / SUBSTEPS as f64;
                for ((err, rate), std) in gps_err
                    .iter_mut()
                    .zip(gps_err_rate.iter_mut())
                    .zip([h_std, h_std, v_std])
                {
                    let kick = libm::sqrt(4.0 * omega * omega * omega * std * std * h);
                    for _ in 0..SUBSTEPS {
                        *rate += (-2.0 * omega * *rate - omega * omega * *err) * h
                            + kick * gps_rng.normal();
                        *err += *rate * h;
                    }
                }
            } else {
                for (err, std) in gps_err.iter_mut().zip([h_std, h_std, v_std]) {
                    *err = alpha * *err + kick * std * gps_rng.normal();
                }
            }
            let speed_noise = GPS_SPEED_STD_MPS * gps_rng.normal();
            let course_noise = GPS_COURSE_STD_DEG * gps_rng.normal();
            let mut white = [0.0; 3];
            if gps.white_std_m != (0.0, 0.0) {
                let (wh, wv) = gps.white_std_m;
                white = [
                    wh * gps_rng.normal(),
                    wh * gps_rng.normal(),
                    wv * gps_rng.normal(),
                ];
            }
            (el.zone != Zone::Tunnel).then(|| Fix {
                position: to_geodetic(
                    east + gps_err[1] + white[1],
                    north + gps_err[0] + white[0],
                    h + gps_err[2] + white[2],
                ),
                speed_mps: (v + speed_noise).max(0.0),
                course_deg: (v >= GPS_COURSE_MIN_SPEED_MPS)
                    .then(|| (psi.to_degrees() + course_noise).rem_euclid(360.0)),
            })
        } else {
            None
        };
        states.push(State {
            position,
            attitude: [roll_body, pitch, psi],
            speed_mps: v,
            specific_force_ned: [acc[0], acc[1], acc[2] - STANDARD_GRAVITY_MPS2],
            accel_noise_std_mps2: spec.accel_noise_std_mps2 + VIBRATION_PER_SPEED * v,
            disturbance_ned: [0.0; 3],
            section: None,
            fix,
        });
    }

    let mut section_rng = Rng::new(seed, Stream::Sections);
    for d in place_sections(&mut section_rng, tunnel.unwrap_or((0, n_rows))) {
        for k in 0..d.rows {
            let st = &mut states[d.start_row + k];
            st.disturbance_ned = d.at(k as f64 * dt);
            st.section = Some(d.label);
        }
    }
    Drive {
        states,
        length_m: path.length_m,
        start: to_geodetic(0.0, 0.0, path.height(0.0).0),
    }
}

/// UTC of the drive's first row.
pub(crate) fn start_unix_ms() -> i64 {
    time::unix_ms(2015, 5, 25, 14, 0, 0)
}

pub(crate) fn simulate(seed: u64, options: &Options) -> Result<Simulation, SimError> {
    let drive = drive(seed, ROUTE_GPS);
    assemble(
        Scenario {
            test: Test::Route,
            seed,
            start_unix_ms: start_unix_ms(),
            states: drive.states,
            gps_rate_hz: LSM303DLHC.rate_hz / GPS_EVERY_ROWS as f64,
            distance_m: drive.length_m,
            location: drive.start,
            labels: SECTION_LABELS.to_vec(),
            device: Device::lsm303dlhc(seed),
        },
        options,
    )
}

/// The tunnel must hold both sections at their longest, with lead and gap.
#[cfg(test)]
const TUNNEL_MIN_S: f64 = SECTION_LEAD_S.1 + 2.0 * SECTION_DURATION_S.1 + SECTION_GAP_S.1 + 2.0;

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // index loops over the three axes
mod tests {
    use super::*;
    use proptest::prelude::{any, prop_assert, prop_assert_eq, proptest, ProptestConfig};

    #[test]
    fn the_tunnel_holds_both_sections() {
        let path = Path::build();
        let profile = Profile::new(&path);
        let tunnel: Vec<&Element> = path
            .elements
            .iter()
            .filter(|e| e.zone == Zone::Tunnel)
            .collect();
        let s_in = tunnel[0].s0;
        let s_out = tunnel.last().map(|e| e.s0 + e.len).unwrap();
        let node = |s: f64| (s / DS_M).round() as usize;
        let seconds = profile.t_arrive[node(s_out)] - profile.t_arrive[node(s_in)];
        assert!(seconds > TUNNEL_MIN_S, "the tunnel takes {seconds} s");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn sections_fit_the_tunnel_and_stay_in_range(
            seed in any::<u64>(),
            start in 0usize..50_000,
            extra_s in 0.0f64..60.0,
        ) {
            let rate = LSM303DLHC.rate_hz;
            let end = start + ((TUNNEL_MIN_S + extra_s) * rate) as usize;
            let sections = place_sections(&mut Rng::new(seed, Stream::Sections), (start, end));
            prop_assert_eq!(sections.len(), 2);
            prop_assert!(sections[0].start_row >= start);
            prop_assert!(sections[0].start_row + sections[0].rows < sections[1].start_row);
            prop_assert!(sections[1].start_row + sections[1].rows <= end);
            for d in &sections {
                let seconds = d.rows as f64 / rate;
                prop_assert!((30.0..=60.0).contains(&seconds));
                for k in 0..d.rows {
                    let m = linalg::norm(d.at(k as f64 / rate));
                    prop_assert!(m >= DISTURBANCE_FLOOR_GAUSS - 1e-12);
                    prop_assert!(m <= DISTURBANCE_PEAK_GAUSS.1 + 1e-12);
                }
            }
        }
    }

    #[test]
    fn stops_are_never_adjacent_grid_nodes() {
        let path = Path::build();
        let mut s: Vec<f64> = path.stops.iter().map(|p| p.0).collect();
        s.push(0.0);
        s.push(path.length_m);
        s.sort_by(f64::total_cmp);
        assert!(s.windows(2).all(|w| w[1] - w[0] > 10.0 * DS_M));
    }

    #[test]
    fn element_poses_are_continuous() {
        let path = Path::build();
        for pair in path.elements.windows(2) {
            let (e, n, psi) = pair[0].pose(pair[0].s0 + pair[0].len);
            let (e1, n1, psi1) = pair[1].pose(pair[1].s0);
            assert!((e - e1).abs() < 1e-6 && (n - n1).abs() < 1e-6 && (psi - psi1).abs() < 1e-12);
        }
    }

    #[test]
    fn height_derivatives_match_finite_differences() {
        let path = Path::build();
        let step = 0.01;
        for k in 1..200 {
            let s = k as f64 * 97.3;
            let (h0, d0, dd0) = path.height(s);
            let (hp, dp, _) = path.height(s + step);
            let (hm, dm, _) = path.height(s - step);
            assert!(((hp - hm) / (2.0 * step) - d0).abs() < 1e-6, "h' at {s}");
            assert!(((dp - dm) / (2.0 * step) - dd0).abs() < 1e-6, "h'' at {s}");
            assert!(h0.is_finite());
        }
    }
}
