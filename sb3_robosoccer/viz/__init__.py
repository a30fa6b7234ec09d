"""Pictures: frames, plots and animations of episodes, and figures of results (matplotlib, Agg)."""
