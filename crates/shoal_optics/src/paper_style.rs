//! The paper's idealised drawing (anti-aliased lines 3 px wide). Being built.
