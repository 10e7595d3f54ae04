// written by a helper
