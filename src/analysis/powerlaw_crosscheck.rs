//! Cross-check of the maximum-likelihood tau and m_min against an independent
//! implementation, Python's `powerlaw` package (Alstott, Bullmore & Plenz 2014), on the
//! same masses. Runs only where `python3 -c "import powerlaw"` works and says that it
//! skipped otherwise (under `CI=true`, where `.ci/run` installs the package, its
//! absence fails the test); the estimator's own tests do not depend on it.

use std::io::Write;
use std::process::Command;

use super::powerlaw::{fit_mle, sample_power_law, MleOptions};
use super::stats::Resampler;

fn python_powerlaw_available() -> bool {
    Command::new("python3")
        .args(["-c", "import powerlaw"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}

#[test]
fn mle_agrees_with_python_powerlaw() {
    if !python_powerlaw_available() {
        // CI installs the package (.ci/run): there its absence is a failure.
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "CI=true but python3 cannot import `powerlaw` (.ci/run installs it)"
        );
        println!(
            "skipped: python3 with the `powerlaw` package is not available (pip install powerlaw)"
        );
        return;
    }
    for (seed, tau, m_min) in [(11u64, 1.835, 5.0), (12, 2.4, 2.0)] {
        // A uniform body on [m_min/10, m_min) holding 40 % of the masses, a power law
        // above.
        let mut rs = Resampler::new(seed);
        let masses: Vec<f64> = (0..4_000)
            .map(|_| {
                if rs.uniform() < 0.4 {
                    m_min * (0.1 + 0.9 * rs.uniform())
                } else {
                    sample_power_law(&mut rs, tau, m_min)
                }
            })
            .collect();
        let mut file = tempfile::NamedTempFile::new().expect("temp file");
        for m in &masses {
            writeln!(file, "{m:e}").expect("write masses");
        }
        let script = "import sys, warnings, numpy as np, powerlaw\n\
                      warnings.simplefilter('ignore')\n\
                      d = np.loadtxt(sys.argv[1])\n\
                      f = powerlaw.Fit(d, discrete=False, verbose=False)\n\
                      print(f.power_law.alpha, f.power_law.xmin, f.power_law.sigma)\n";
        let out = Command::new("python3")
            .args(["-c", script])
            .arg(file.path())
            .output()
            .expect("run python3");
        assert!(
            out.status.success(),
            "python failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8_lossy(&out.stdout);
        let nums: Vec<f64> = text
            .split_whitespace()
            .map(|t| t.parse().expect("a number from python"))
            .collect();
        let (py_tau, py_m_min, py_err) = (nums[0], nums[1], nums[2]);
        // Scan every distinct mass, as the Python package does.
        let opts = MleOptions {
            max_candidates: usize::MAX,
            min_tail: 2,
            gof_replicates: 0,
            ..MleOptions::default()
        };
        let ours = fit_mle(&masses, &opts).unwrap();
        println!(
            "seed {seed}: shatter tau = {:.4} +- {:.4}, m_min = {:.4}; powerlaw tau = {py_tau:.4} +- {py_err:.4}, m_min = {py_m_min:.4} (true {tau}, {m_min})",
            ours.tau, ours.tau_err, ours.m_min
        );
        assert!(
            (ours.tau - py_tau).abs() < 0.5 * ours.tau_err,
            "tau {} vs {py_tau}",
            ours.tau
        );
        assert!(
            (ours.m_min / py_m_min - 1.0).abs() < 0.1,
            "m_min {} vs {py_m_min}",
            ours.m_min
        );
        assert!((ours.tau_err - py_err).abs() < 0.1 * ours.tau_err);
    }
}
