"""Placeholder main job (replaced by the full demo)."""


def main() -> int:
    print("pitchstab demo")
    return 0
