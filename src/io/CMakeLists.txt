# Module io: see docs/architecture.md.
