//! Closed-loop metrics: settling, overshoot, rise time, IAE, disturbance peak/recovery/residual.
