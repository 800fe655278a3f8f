//! Fits and estimators over stored results: critical point, log-fits, power-law
//! exponent, velocity-distribution collapse.
