"""Widgets of the labrig terminal UI (image view, error dialog)."""
