"""Calibration of the controller's model: the sweep through the emulator, the sweep table, the fit."""
