"""Learning offline from a recorded session (`sessions`): the Phase I executions and the
Phase II relation instances rebuilt from the recorded topics, with the live nodes' core calls."""
