# Module pipeline: see docs/architecture.md. Sources are added as the module grows.
