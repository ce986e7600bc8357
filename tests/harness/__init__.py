"""Test machinery: the child-process runner and the raw ctypes FMU adapter."""
