# Python client (package armplan, CLI armctl): stubs come from proto/ (armplan_python_stubs).
