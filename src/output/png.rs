//! PNG previews (being written: issue 4).
