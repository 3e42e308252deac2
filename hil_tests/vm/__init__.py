"""A throw-away QEMU guest with real vcan, for machines whose kernel has no CAN.

`hil_tests.vm.runner` fetches Debian's stock kernel (cached under `hil_tests/.cache/`), builds a tiny
initramfs, boots `qemu-system-x86_64 -accel tcg` with the host's root shared over 9p, creates vcan0 inside
and runs one command on the host's own file tree. See docs/hil.md.
"""
