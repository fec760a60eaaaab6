"""The one exception type of the orchestrator: its message is the one line a user sees."""


class CoSimulationError(RuntimeError):
    """A co-simulation could not go on. ``partial`` holds the results computed so far."""

    def __init__(self, message: str, partial=None):
        super().__init__(message)
        self.partial = partial
