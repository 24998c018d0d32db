"""Target queue node: loads the debris world and orders the targets (Algorithm 1)."""
