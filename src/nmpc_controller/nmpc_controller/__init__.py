"""NMPC node (CasADi): tracks the leg under thruster saturation and keep-out."""
