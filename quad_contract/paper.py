"""The study the bench reproduces, by name: the paper's noise colors and control laws, in
its order (Tables 5-9), so that every table and figure lists them alike (pure)."""

PAPER_NOISES = ("white", "pink", "brown", "blue", "purple")
PAPER_LAWS = ("pid", "lyapunov", "backstepping")
