//! soilbin-report (skeleton).
