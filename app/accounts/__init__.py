"""Operator accounts: password hashing, login tokens, the failed-login limiter."""
