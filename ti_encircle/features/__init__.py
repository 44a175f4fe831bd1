"""Features as plug-ins: the registry and one folder a feature (docs/architecture.md)."""
