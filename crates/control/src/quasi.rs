//! Rational functions with pure delays, evaluated exactly (`e^{-jωT}`, no Padé).
