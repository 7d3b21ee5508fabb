"""Scenario scripts for the DP-CBF toolchain (paper section VI). Not part of the runtime."""
