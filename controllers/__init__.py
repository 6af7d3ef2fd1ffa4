"""The controllers shipped with wbc; each module is one controller, registered as an entry point."""
