//! rtkwave umbrella (under construction).
