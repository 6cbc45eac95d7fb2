"""Tests of the MuJoCo Playground / MJX / Brax integration (make test-playground)."""
