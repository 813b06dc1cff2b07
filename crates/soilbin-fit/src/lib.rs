//! soilbin-fit (skeleton).
