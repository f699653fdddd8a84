//! vt-marl (placeholder; see ARCHITECTURE.md).
