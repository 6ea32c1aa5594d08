//! Closed-loop metrics on sampled signals: 2 % settling, overshoot, rise time, IAE, disturbance peak, recovery, residual amplitude.
