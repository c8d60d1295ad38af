# Cross-module regression tests on saved scenes.
