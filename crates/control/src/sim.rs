//! A linear closed-loop simulator: exact-ZOH plant, delay line, discrete controller.
