"""Rerun logging: sinks, entity paths, blueprints and per-frame logging."""
