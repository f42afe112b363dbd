# The paper's problem, built in: the arena, case, backend and detection groups describe it (the default task).
name: arena
