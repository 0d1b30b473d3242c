//! rtkwave-sim (under construction).
