"""Scenario texts shared by the campaign tests (tests/test_ensemble.py, tests/test_dask.py)."""


def haar_campaign(*, name: str, seed: int, horizon: float) -> str:
    """Law (9), 5 agents, Haar initial rotations on a random QSC graph: the paper's campaign."""
    return f"""
name: {name}
num_agents: 5
seed: {seed}
horizon: {horizon!r}
log_period: 0.5
initial: {{rotations: haar, translations: unit_cube}}
law: {{kind: first_absolute}}
graph: {{kind: random, density: 0.5}}
integrator: {{scheme: runge_kutta3, accuracy: 1.0e-6, max_step: 0.5}}
"""
