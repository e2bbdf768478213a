"""``python -m flexarm``: the flexarm command line."""

from .cli import main

if __name__ == "__main__":
    main()
