//! rtkwave-orbit (under construction).
