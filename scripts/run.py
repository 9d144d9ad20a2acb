"""Same as the ``torchgf`` command: ``python scripts/run.py experiment=frame_transform``."""

from torchgf.cli import main

if __name__ == "__main__":
    main()
