//! vt-sensors (placeholder; see ARCHITECTURE.md).
