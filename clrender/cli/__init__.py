"""The `clrender` command line: the entry point (main), the arguments every command shares (args),
and the commands that belong to no other layer (render, devices, explain)."""
