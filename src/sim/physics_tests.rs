//! Physics tests of the whole simulator: conservation laws in free flight, the energy
//! of a freely vibrating disc, the momentum balance of an impact, the two limits of
//! impact speed, determinism, and the agreement of the two integrators.

use rand_chacha::rand_core::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;

/// A disc far above the plate, barely moving, then shaken with random velocities;
/// `elastic`: no breaking and no damping (before the keys `set`).
fn shaken(radius: f64, elastic: bool, amplitude: f64, set: &[(&str, &str)]) -> World {
    let mut p = Params {
        radius,
        v0: 1.0,
        theta: 1e-3,
        ..Params::default()
    };
    if elastic {
        p.strength.breaking = false;
        p.contact_damping = 0.0;
        p.plate_damping = 0.0;
        p.beam_damping = 0.0;
        p.internal_damping = 0.0;
    }
    for (k, v) in set {
        p.set(k, v).unwrap();
    }
    let mut w = World::new(&p).unwrap();
    w.shift(Vec2::new(0.0, 10.0 * radius));
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut u = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
    let n = w.len();
    let dv: Vec<Vec2> = (0..n).map(|_| Vec2::new(u(), u()) * amplitude).collect();
    let dw: Vec<f64> = (0..n).map(|_| u() * amplitude / 0.5).collect();
    w.perturb(&dv, &dw);
    w
}

fn total(e: &Energies) -> f64 {
    e.kinetic + e.beams + e.contacts + e.plate + e.broken + e.damped
}

/// Relative drifts of the total energy over 10^4 steps, sampled every 500 steps.
fn energy_drift(w: &mut World) -> (f64, Energies) {
    let t0 = total(&w.energies());
    let mut worst: f64 = 0.0;
    for k in 0..10_000 {
        w.step();
        if k % 500 == 499 {
            worst = worst.max((total(&w.energies()) - t0).abs() / t0);
        }
    }
    (worst, w.energies())
}

/// The beams are conservative and the integrator accurate: with breaking and damping
/// off and the polygon contacts made negligibly soft, the energy of a freely
/// vibrating disc stays within 0.1 % over 10^4 steps.
#[test]
fn free_vibration_conserves_energy() {
    let mut w = shaken(5.0, true, 50.0, &[("young_modulus", "100")]);
    let (worst, e) = energy_drift(&mut w);
    eprintln!(
        "free vibration, beams only: kinetic {:.3e} beams {:.3e} erg; worst drift {worst:.2e}",
        e.kinetic, e.beams
    );
    assert!(e.beams > 0.05 * total(&e), "the disc really vibrates");
    assert!(worst < 1e-3, "energy drift {worst}");
}

/// The overlap contact law (force E A / L_c along the normal of the contact line) is
/// not the gradient of a potential: with contacts on, the energy (with the contact
/// energy estimated from the overlap) only stays close, not exactly conserved.
#[test]
fn free_vibration_with_contacts_stays_close() {
    let mut w = shaken(5.0, true, 50.0, &[]);
    let (worst, e) = energy_drift(&mut w);
    eprintln!(
        "free vibration with contacts: kinetic {:.3e} beams {:.3e} contacts {:.3e} erg; worst drift {worst:.2e}",
        e.kinetic, e.beams, e.contacts
    );
    assert!(e.contacts > 0.01 * total(&e), "contacts are engaged");
    assert!(worst < 0.03, "energy drift {worst}");
}

#[test]
fn free_flight_conserves_momenta() {
    let mut w = shaken(5.0, false, 50.0, &[]);
    let (p0, l0) = (w.momentum(), w.angular_momentum());
    let scale = w.len() as f64 * 50.0;
    for _ in 0..3000 {
        w.step();
    }
    let (p1, l1) = (w.momentum(), w.angular_momentum());
    eprintln!("momentum {p0:?} -> {p1:?}; angular {l0:.6e} -> {l1:.6e}");
    assert!((p1 - p0).norm() < 1e-9 * scale, "{p0:?} {p1:?}");
    assert!((l1 - l0).abs() < 1e-9 * l0.abs().max(scale), "{l0} {l1}");
}

/// The internal damping takes energy from the vibration only: with it on, a freely
/// vibrating (and translating, spinning) disc keeps its momentum and angular momentum,
/// the energy it takes is the energy the vibration loses (the balance closes), and
/// after 10^4 steps at gamma dt ~ 1e-3 most of the vibration is gone while the rigid
/// motion is untouched.
#[test]
fn internal_damping_takes_the_vibration_and_keeps_the_momenta() {
    let gamma = 1e-3 / shaken(5.0, true, 50.0, &[]).dt;
    let set = [
        ("young_modulus", "100"),
        ("internal_damping", &*format!("{gamma}")),
    ];
    let mut w = shaken(5.0, true, 50.0, &set);
    // A rigid motion on top: a drift and a spin about the disc's centre.
    let n = w.len();
    let c = w.positions().iter().fold(Vec2::zeros(), |a, b| a + b) / n as f64;
    let spin = 20.0;
    let dv: Vec<Vec2> = (0..n)
        .map(|i| {
            Vec2::new(
                30.0 - spin * (w.positions()[i].y - c.y),
                -40.0 + spin * (w.positions()[i].x - c.x),
            )
        })
        .collect();
    w.perturb(&dv, &vec![spin; n]);
    let (p0, l0) = (w.momentum(), w.angular_momentum());
    let e0 = total(&w.energies());
    // The energy of the rigid motion, from the momenta about the centre of mass.
    let rigid = {
        let m: f64 = w.masses().iter().sum();
        let x = (0..n).fold(Vec2::zeros(), |a, i| a + w.positions()[i] * w.masses()[i]) / m;
        let v = p0 / m;
        let j: f64 = (0..n)
            .map(|i| w.masses()[i] * (w.positions()[i] - x).norm_squared() + w.inertias()[i])
            .sum();
        let l = l0 - m * (x.x * v.y - x.y * v.x);
        0.5 * m * v.norm_squared() + 0.5 * l * l / j
    };
    let (worst, e) = energy_drift(&mut w);
    let (p1, l1) = (w.momentum(), w.angular_momentum());
    let scale = n as f64 * 50.0;
    let left = e.kinetic + e.beams - rigid;
    eprintln!(
        "internal damping: e0 {e0:.4e}, rigid {rigid:.4e}, damped {:.4e}, vibration left {left:.3e}; \
         worst drift {worst:.2e}; p {p0:?} -> {p1:?}; L {l0:.6e} -> {l1:.6e}",
        e.damped
    );
    assert!(worst < 1e-3, "energy balance {worst}");
    assert!(e.damped > 0.5 * (e0 - rigid), "the vibration is damped");
    assert!(left > 0.0 && left < 0.01 * (e0 - rigid), "{left}");
    assert!((p1 - p0).norm() < 1e-9 * scale, "{p0:?} {p1:?}");
    assert!((l1 - l0).abs() < 1e-9 * l0.abs().max(scale), "{l0} {l1}");
}

fn run(radius: f64, v0: f64, seed: u64, set: &[(&str, &str)]) -> RunResult {
    let mut p = Params {
        radius,
        v0,
        seed,
        ..Params::default()
    };
    for (k, v) in set {
        p.set(k, v).unwrap();
    }
    simulate(&p, &RunOptions::default()).unwrap()
}

#[test]
fn normal_impact_keeps_x_momentum_zero() {
    let r = run(10.0, 600.0, 2, &[]);
    let px: f64 = r.fragments.iter().map(|f| f.mass * f.vx).sum();
    let mass: f64 = r.fragments.iter().map(|f| f.mass).sum();
    eprintln!(
        "normal impact: {} fragments, px / (m v0) = {:.2e}",
        r.n_fragments,
        px / (r.m_total * 600.0)
    );
    assert!((mass - r.m_total).abs() < 1e-9 * r.m_total);
    assert!(px.abs() < 0.01 * r.m_total * 600.0);
    assert!(r.n_broken > 0);
}

#[test]
fn slow_impact_leaves_the_disc_whole() {
    let r = run(10.0, 20.0, 1, &[]);
    eprintln!(
        "v0 = 20: m_max/m_tot = {:.4}, {} broken",
        r.m_max / r.m_total,
        r.n_broken
    );
    assert!(r.m_max / r.m_total > 0.95);
}

#[test]
fn fast_impact_shatters_the_disc() {
    let r = run(10.0, 2000.0, 1, &[]);
    eprintln!(
        "v0 = 2000: m_max/m_tot = {:.4}, {} fragments",
        r.m_max / r.m_total,
        r.n_fragments
    );
    assert!(r.m_max / r.m_total < 0.2);
}

#[test]
fn same_seed_same_result_other_seed_other_lattice() {
    let strip = |r: &RunResult| {
        let mut v = serde_json::to_value(r).unwrap();
        let m = v.as_object_mut().unwrap();
        m.remove("wall_seconds");
        m.remove("polygon_steps_per_second");
        serde_json::to_string(&v).unwrap()
    };
    let a = run(4.0, 800.0, 3, &[]);
    let b = run(4.0, 800.0, 3, &[]);
    let c = run(4.0, 800.0, 4, &[]);
    assert_eq!(strip(&a), strip(&b));
    assert_ne!(strip(&a), strip(&c));
}

#[test]
fn verlet_and_gear_agree_on_fragment_statistics() {
    // Over a few seeds, the damage and the largest fragment agree within the
    // seed-to-seed scatter.
    let (mut dg, mut dv, mut mg, mut mv) = (0.0, 0.0, 0.0, 0.0);
    let seeds = [1, 2, 3];
    for s in seeds {
        let g = run(6.0, 700.0, s, &[]);
        let v = run(6.0, 700.0, s, &[("integrator", "verlet")]);
        dg += g.damage_ratio;
        dv += v.damage_ratio;
        mg += g.m_max / g.m_total;
        mv += v.m_max / v.m_total;
    }
    let n = seeds.len() as f64;
    let (dg, dv, mg, mv) = (dg / n, dv / n, mg / n, mv / n);
    eprintln!("gear d = {dg:.4}, m_max = {mg:.3}; verlet d = {dv:.4}, m_max = {mv:.3}");
    assert!((dg - dv).abs() < 0.15 * dg, "damage {dg} vs {dv}");
    assert!((mg - mv).abs() < 0.15, "m_max {mg} vs {mv}");
}

#[test]
fn diverging_run_is_an_error() {
    let p = Params {
        radius: 4.0,
        v0: 300.0,
        dt: 1e-5,
        force: true,
        ..Params::default()
    };
    match simulate(&p, &RunOptions::default()) {
        Err(SimError::Diverged { reason, .. }) => eprintln!("diverged: {reason}"),
        other => panic!("expected divergence, got {:?}", other.map(|r| r.n_broken)),
    }
}

#[test]
fn too_large_dt_is_refused() {
    let p = Params {
        radius: 4.0,
        dt: 1e-5,
        ..Params::default()
    };
    assert!(matches!(
        World::new(&p),
        Err(SimError::TimeStepTooLarge { .. })
    ));
}

#[test]
fn on_the_frictionless_plate_only_the_normal_speed_counts() {
    // No force of the model depends on the common x-velocity (the plate has no
    // friction; contacts, damping and beams see relative velocities only), so an
    // oblique impact is the normal one at v_n = v0 sin(theta), carried sideways:
    // the same beams break and the same fragments form (to rounding).
    let vn = 600.0;
    let normal = run(5.0, vn, 2, &[]);
    for theta in ["60", "45"] {
        let th: f64 = theta.parse().unwrap();
        let v0 = vn / th.to_radians().sin();
        let oblique = run(5.0, v0, 2, &[("theta", theta)]);
        assert_eq!(oblique.n_broken, normal.n_broken, "theta {theta}");
        assert_eq!(oblique.n_fragments, normal.n_fragments, "theta {theta}");
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-300);
        assert!(rel(oblique.m_max, normal.m_max) < 1e-9, "theta {theta}");
        assert!(
            rel(oblique.plate_force_max, normal.plate_force_max) < 1e-6,
            "theta {theta}: {} vs {}",
            oblique.plate_force_max,
            normal.plate_force_max
        );
        // The fragments move like the normal ones plus v0 cos(theta) sideways.
        let vx = v0 * th.to_radians().cos();
        let p_x: f64 = oblique.fragments.iter().map(|f| f.mass * f.vx).sum();
        assert!(
            rel(p_x, oblique.m_total * vx) < 1e-9,
            "theta {theta}: {p_x}"
        );
    }
    assert!(normal.n_broken > 0);
}

/// One reference run of the current model, pinned to the bit: R = 8 cm, v0 = 1500
/// cm/s, seed 2. Model 3 (62b729a, before strength disorder) gave 425 broken beams,
/// 104 fragments in 15036 steps, m_max 76.05739665569999 g, e_broken
/// 76889835.52010839 erg, e_kinetic_final 520777233.36767054 erg, plate_force_max
/// 3441843032.975784 dyn; model 4 (the faster beam arithmetic, other rounding only)
/// breaks the same beams at the same steps, and its continuous figures below are those
/// within 2.3e-12 relative. `weibull_k = 0` must reproduce them exactly. A change that
/// alters them must bump `MODEL_VERSION` and update them.
#[test]
fn without_disorder_the_reference_run_is_reproduced_to_the_bit() {
    assert_eq!(
        MODEL_VERSION, 4,
        "new model version: update the reference figures"
    );
    let r = run(8.0, 1500.0, 2, &super::params::MODEL_3);
    assert_eq!((r.n_polygons, r.n_beams), (221, 606));
    assert_eq!((r.n_broken, r.n_fragments, r.steps), (425, 104, 15036));
    assert_eq!(r.m_max.to_bits(), 76.05739665569999f64.to_bits());
    assert_eq!(r.e_broken.to_bits(), 76889835.52009715f64.to_bits());
    assert_eq!(r.e_kinetic_final.to_bits(), 520777233.3688722f64.to_bits());
    assert_eq!(r.plate_force_max.to_bits(), 3441843032.9758053f64.to_bits());
}

/// Strength disorder changes what breaks but not the lattice of the seed.
#[test]
fn disorder_keeps_the_lattice_and_changes_the_breaking() {
    let plain = Params {
        radius: 8.0,
        seed: 2,
        ..Params::default()
    };
    let mut weak = plain.clone();
    weak.strength.weibull_k = 5.0;
    let (a, b) = (Disc::build(&plain).unwrap(), Disc::build(&weak).unwrap());
    assert_eq!(a.polygons.len(), b.polygons.len());
    for (x, y) in a.beams.iter().zip(&b.beams) {
        assert_eq!((x.i, x.j, x.l0.to_bits()), (y.i, y.j, y.l0.to_bits()));
    }
    let r0 = run(8.0, 1500.0, 2, &[]);
    let r5 = run(8.0, 1500.0, 2, &[("weibull_k", "5")]);
    assert_eq!(r0.n_beams, r5.n_beams);
    assert_ne!(
        (r0.n_broken, r0.m_max.to_bits()),
        (r5.n_broken, r5.m_max.to_bits())
    );
}

/// The frame hook sees step 0, every `frame_every` steps and the last step, with the
/// state of that step, and changes no bit of the results.
#[test]
fn frames_come_on_schedule_and_change_nothing() {
    let p = Params {
        radius: 4.0,
        v0: 800.0,
        seed: 3,
        ..Params::default()
    };
    let plain = simulate(&p, &RunOptions::default()).unwrap();
    let opts = RunOptions {
        frame_every: 37,
        ..RunOptions::default()
    };
    let mut seen: Vec<(u64, f64, usize, usize, f64)> = Vec::new();
    let framed = simulate_frames(&p, &opts, &mut |s, breaks| {
        assert_eq!(s.broken.len(), breaks.len());
        assert!(breaks.iter().zip(&s.broken).all(|(b, &k)| b.beam == k));
        assert!(breaks.iter().all(|b| b.step <= s.step));
        let n = s.x.len();
        assert!([&s.y, &s.psi, &s.vx, &s.vy, &s.omega]
            .iter()
            .all(|v| v.len() == n));
        let px: f64 = s.vx.iter().sum();
        seen.push((s.step, s.t, n, breaks.len(), px));
    })
    .unwrap();
    let strip = |r: &RunResult| {
        let mut v = serde_json::to_value(r).unwrap();
        let m = v.as_object_mut().unwrap();
        m.remove("wall_seconds");
        m.remove("polygon_steps_per_second");
        v.to_string()
    };
    assert_eq!(strip(&plain), strip(&framed), "frames change no result");
    assert_eq!(plain.polygon_fragment, framed.polygon_fragment);
    let steps: Vec<u64> = seen.iter().map(|f| f.0).collect();
    let mut want: Vec<u64> = (0..=plain.steps).step_by(37).collect();
    if plain.steps % 37 != 0 {
        want.push(plain.steps);
    }
    assert_eq!(steps, want);
    assert!(seen.iter().all(|f| f.2 == plain.n_polygons as usize));
    assert_eq!(seen.first().unwrap().1, 0.0);
    assert_eq!(seen.last().unwrap().1, plain.t_end);
    assert_eq!(seen.last().unwrap().3, plain.n_broken as usize);
    // The first frame: every polygon moves at v0 straight down.
    let first = seen.first().unwrap();
    assert!(first.4.abs() < 1e-9 * 800.0 * first.2 as f64, "{}", first.4);
    assert!(plain.n_broken > 0, "a run that breaks");
}

/// One run split over 1, 2 and 3 threads gives the same results bit for bit: every
/// observable, the fragment of every polygon, and the whole state at two times (a
/// breaking impact, oblique, with beam and internal damping, so that every force path
/// is used).
#[test]
fn the_thread_count_changes_no_bit() {
    let p = Params {
        radius: 8.0,
        v0: 1500.0,
        theta: 70.0,
        seed: 2,
        beam_damping: 1e3,
        internal_damping: 2e3,
        ..Params::default()
    };
    let bits = |s: &Snapshot| {
        let mut v: Vec<u64> = vec![s.t.to_bits(), s.step];
        for a in [&s.x, &s.y, &s.psi, &s.vx, &s.vy, &s.omega] {
            v.extend(a.iter().map(|x| x.to_bits()));
        }
        v.extend(s.broken.iter().map(|&k| k as u64));
        v
    };
    let go = |threads: usize| {
        let opts = RunOptions {
            snapshots: vec![2e-4, 1e-3],
            threads,
            ..RunOptions::default()
        };
        let r = simulate(&p, &opts).unwrap();
        let mut v = serde_json::to_value(&r).unwrap();
        let m = v.as_object_mut().unwrap();
        m.remove("wall_seconds");
        m.remove("polygon_steps_per_second");
        let snaps: Vec<Vec<u64>> = r.snapshots.iter().map(bits).collect();
        (v.to_string(), r.polygon_fragment.clone(), snaps, r.n_broken)
    };
    let one = go(1);
    assert!(one.3 > 100, "a run that breaks: {} beams", one.3);
    assert_eq!(one.2.len(), 2);
    for threads in [2, 3] {
        let other = go(threads);
        assert!(one.0 == other.0, "{threads} threads: other observables");
        assert_eq!(one.1, other.1, "{threads} threads: other fragments");
        assert!(one.2 == other.2, "{threads} threads: another state");
    }
}

/// More threads than a run can be split over is an error, before any disc is built.
#[test]
fn too_many_threads_are_refused() {
    let err = World::with_threads(&Params::default(), MAX_THREADS + 1).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("at most 64"), "{msg}");
}
