"""WalkerX-like dual-arm model (from public data) and its clamping-controller spec."""
