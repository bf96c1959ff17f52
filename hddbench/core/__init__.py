"""Core numerics that know no benchmark problem (state spaces in, numbers out)."""
