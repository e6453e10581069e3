"""Browser (end-to-end) tests of the dashboard; a package so that its conftest does not shadow tests/app/conftest.py."""
