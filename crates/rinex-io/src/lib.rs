//! rtkwave-rinex-io (under construction).
