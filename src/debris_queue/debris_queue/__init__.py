"""Target queue node: loads the debris world and orders the targets (paper Algorithm 1)."""
