//! Simulator step benchmark: polygon-steps per second (one thread unless told), for R = 10, 20 and
//! 30 cm discs (a = 1 cm) during the impact (v0 = 250 cm/s, normal), measured from
//! the first contact with the plate on. Run with `cargo bench --bench step`; pass
//! `-- --steps N` to change the number of timed steps per radius (default 3000) and
//! `-- --radius R` to time one radius only, `-- --threads N` to split each step over N
//! threads (`World::with_threads`).
//!
//! The last two columns count CPU seconds (all threads) instead of wall seconds.
//!
//! A shared host's speed drifts (by up to 2x within minutes here), so a figure of one
//! build alone says little about a change. To compare two builds, run their bench
//! binaries (`target/release/deps/step-*`) at the same time, one per core
//! (`taskset -c 0` and `taskset -c 1`), swapping the cores each round: both see the
//! same drift, and the ratio of their figures repeats to about 1 % (two copies of one
//! binary: 0.997 to 1.011 over 4 rounds).

use std::time::Instant;

use shatter::sim::{Params, World};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    // The value after `--name`, if it is there and parses.
    let arg = |name: &str| {
        let k = args.iter().position(|a| a == name)?;
        args.get(k + 1)?.parse::<f64>().ok()
    };
    let steps = arg("--steps").map_or(3000, |s| s as u64);
    let radii = arg("--radius").map_or(vec![10.0, 20.0, 30.0], |r| vec![r]);
    let threads = arg("--threads").map_or(1, |t| t as usize);
    println!(
        "radius_cm polygons beams threads dt_s steps seconds polygon_steps_per_second cpu_seconds polygon_steps_per_cpu_second"
    );
    for radius in radii {
        let p = Params {
            radius,
            v0: 250.0,
            ..Params::default()
        };
        let mut w = World::with_threads(&p, threads).expect("valid parameters");
        while !w.touching {
            w.step();
        }
        // Into the impact: the compression wave has entered the disc.
        for _ in 0..200 {
            w.step();
        }
        let (start, cpu0) = (Instant::now(), cpu_seconds());
        for _ in 0..steps {
            w.step();
        }
        let secs = start.elapsed().as_secs_f64();
        let cpu = cpu_seconds() - cpu0;
        println!(
            "{radius} {} {} {threads} {:.3e} {steps} {secs:.3} {:.3e} {cpu:.3} {:.3e}",
            w.len(),
            w.disc.beams.len(),
            w.dt,
            w.len() as f64 * steps as f64 / secs,
            w.len() as f64 * steps as f64 / cpu
        );
    }
}

/// CPU seconds used by this process so far, all threads (on a loaded host the wall
/// clock counts other processes' time too; with one thread this does not).
fn cpu_seconds() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec into the valid pointer it is given.
    unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}
