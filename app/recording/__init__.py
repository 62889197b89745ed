"""Session recordings: one MCAP file per control session, for Foxglove, Lichtblick and replay."""
