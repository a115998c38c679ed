"""The project's agents, registered: each module of this package registers one family of
agents with :func:`vreact.agents.registry.register_agent` (its config dataclasses, labels,
model roles and build functions), and the registry imports every module here the first
time it is asked. A module here imports torch, the world and the agent's classes only
inside its build functions, so that listing the agents stays light.

Adding an agent to the project is adding one module here (the agent's class may live in
it too); nothing else names agents."""
