"""The LinMPC-LinGP step as generated C: export, host build (ctypes), Cortex-M4F build under QEMU."""
