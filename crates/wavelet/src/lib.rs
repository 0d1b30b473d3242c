//! rtkwave-wavelet (under construction).
