"""Pictures: the off-screen GL backend, the paper's figures and trajectory videos."""
