"""The built-in flight computer: navigation, guidance, control laws, degraded modes (SPEC §3, §7)."""
