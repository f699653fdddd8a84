//! vt-sim (placeholder; see ARCHITECTURE.md).
