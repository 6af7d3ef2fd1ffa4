"""Robot models shipped with wbc: one MJCF per robot plus its robot description (TOML)."""
