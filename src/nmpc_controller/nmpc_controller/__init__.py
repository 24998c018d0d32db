"""Nonlinear MPC node (CasADi): tracks the planned leg under thruster saturation and keep-out constraints."""
