"""The built-in robot skills, registered through the `arborist.plugins` entry point group."""
