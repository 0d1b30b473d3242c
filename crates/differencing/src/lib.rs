//! rtkwave-differencing (under construction).
