//! vt-tasks (placeholder; see ARCHITECTURE.md).
