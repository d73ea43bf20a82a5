"""Placeholder: this plugin module is being written; it registers no component yet."""
