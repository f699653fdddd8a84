//! vt-nets (placeholder; see ARCHITECTURE.md).
