"""`sparring-replay` (placeholder)."""


def main(argv: list[str] | None = None) -> int:
    return 0
