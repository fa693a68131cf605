"""Built-in study files (``railhunt study NAME``): see docs/studies.md."""
