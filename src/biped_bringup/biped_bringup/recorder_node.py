"""Placeholder for the `recorder_node` executable: the node is not written yet."""

import sys


def main() -> None:
    """Exit with a clear message until the real node lands."""
    sys.exit("recorder_node: not implemented yet (placeholder from the workspace skeleton)")


if __name__ == "__main__":
    main()
