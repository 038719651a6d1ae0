"""Hand-written numpy references for pmleg (independent of derive/ and generated/)."""
