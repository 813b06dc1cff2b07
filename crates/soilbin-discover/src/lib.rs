//! soilbin-discover (skeleton).
