//! rtkwave-kalman (under construction).
