//! Bad-scenario corpus (filled in below).
