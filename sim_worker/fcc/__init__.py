"""The built-in flight computer: navigation, guidance, control laws, degraded modes (docs/domain.md §3, §7)."""
