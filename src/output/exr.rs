//! EXR render passes (being written: issue 4).
