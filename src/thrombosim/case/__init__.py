"""The case: validated parameter sections with units, presets and case files."""
