"""Run one command inside a throw-away QEMU guest that has a real vcan0.

For machines whose kernel has no CAN (no vcan module, no AF_CAN), see
`../shared/notes/vcan-without-kernel-support.md`. What it does:

1. finds its tools (`qemu-system-x86_64`, a static busybox), installing the Debian package with apt-get when
   one is missing and we are root, else failing with the `apt-get install ...` line to type;
2. fetches Debian's stock kernel `linux-image-<newest>-amd64-unsigned` with `apt-get download` and unpacks it
   with `dpkg -x` into `hil_tests/.cache/` (never the `-cloud` flavour: it has no CAN), once;
3. builds a tiny initramfs (written here as a newc cpio, no `cpio` tool needed) holding the static busybox and
   the virtio/9p modules, their load order resolved from the modules' own `depends=` (no depmod needed);
   cached per kernel;
4. boots `qemu-system-x86_64 -accel tcg` with the host's root shared over 9p; the initramfs mounts it and
   hands over to `hil_tests/vm/guest.sh` as PID 1 on the host's own file tree, which loads the CAN modules,
   creates vcan0, runs the command in the project directory, writes its exit code and output to a job folder
   under the cache, and powers the guest off.

Every wait has a timeout: boot, run and shutdown. The guest has no network device (loopback only).

Command line: ``python -m hil_tests.vm.runner [options] -- COMMAND [ARG...]``; exit code = the command's.
"""

from __future__ import annotations

import argparse
import fcntl
import gzip
import hashlib
import io
import lzma
import os
import queue
import re
import shlex
import shutil
import stat
import subprocess
import sys
import threading
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
GUEST_SCRIPT = Path(__file__).resolve().with_name("guest.sh")

# Modules the initramfs needs to mount the host root over 9p (dependencies are added from modinfo).
BOOT_MODULES = ("virtio_pci", "9pnet_virtio", "9p")
# Modules the guest loads from the host tree for CAN (dependencies likewise).
CAN_MODULES = ("can_raw", "vcan")
# Environment variables passed into the guest command, besides those given with --env.
PASS_ENV_PREFIXES = ("HIL_", "HYPOTHESIS_", "PYTEST_ADDOPTS")

DEFAULT_BOOT_TIMEOUT = 180.0
DEFAULT_RUN_TIMEOUT = 600.0
DEFAULT_SHUTDOWN_TIMEOUT = 30.0


class VmError(Exception):
    """The runner itself failed (a missing tool, a fetch, a boot that never came up): one clear line."""


def log(msg: str) -> None:
    print(f"hil-vm: {msg}", file=sys.stderr, flush=True)


def cache_dir() -> Path:
    return Path(os.environ.get("HIL_CACHE", REPO_ROOT / "hil_tests" / ".cache")).resolve()


# --------------------------------------------------------------------------------------------- tools
def _is_root() -> bool:
    return os.geteuid() == 0


def _apt_allowed() -> bool:
    return os.environ.get("HIL_NO_APT", "0") != "1" and shutil.which("apt-get") is not None and _is_root()


def apt_install(package: str) -> None:
    log(f"apt-get install -y {package}")
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    cmd = ["apt-get", "install", "-y", "-qq", "--no-install-recommends", package]
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=900)
    if res.returncode != 0:
        # A fresh machine may have no package lists yet.
        subprocess.run(["apt-get", "update", "-qq"], env=env, capture_output=True, timeout=600)
        res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=900)
    if res.returncode != 0:
        tail = (res.stderr or res.stdout).strip().splitlines()[-1:] or ["?"]
        raise VmError(f"apt-get install {package} failed: {tail[0]}")


def ensure_tool(binary: str, package: str, candidates: Iterable[str] = ()) -> str:
    """Path of `binary`; installs `package` with apt-get if missing (root only), else a clear error."""
    for cand in (*candidates, binary):
        found = shutil.which(cand) if "/" not in cand else (cand if os.access(cand, os.X_OK) else None)
        if found:
            return found
    if _apt_allowed():
        apt_install(package)
        found = shutil.which(binary)
        if found:
            return found
    raise VmError(f"{binary} not found: apt-get install {package}")


def is_static_elf(path: str) -> bool:
    """True when the ELF file has no program interpreter (statically linked)."""
    with open(path, "rb") as fh:
        head = fh.read(64)
        if head[:4] != b"\x7fELF" or head[4] != 2:
            return False
        phoff = int.from_bytes(head[0x20:0x28], "little")
        phentsize = int.from_bytes(head[0x36:0x38], "little")
        phnum = int.from_bytes(head[0x38:0x3A], "little")
        fh.seek(phoff)
        table = fh.read(phentsize * phnum)
    for i in range(phnum):
        if int.from_bytes(table[i * phentsize : i * phentsize + 4], "little") == 3:  # PT_INTERP
            return False
    return True


def find_static_busybox() -> str:
    for cand in ("/bin/busybox", "/usr/bin/busybox", shutil.which("busybox") or ""):
        if cand and os.path.exists(cand) and is_static_elf(cand):
            return cand
    if _apt_allowed():
        apt_install("busybox-static")
        for cand in ("/bin/busybox", "/usr/bin/busybox"):
            if os.path.exists(cand) and is_static_elf(cand):
                return cand
    raise VmError("a static busybox was not found: apt-get install busybox-static")


# -------------------------------------------------------------------------------------------- kernel
_FLAVOUR_RE = re.compile(r"^linux-image-(\d[^\s]*)-amd64-unsigned\s")


def _version_key(version: str) -> tuple[int, ...]:
    return tuple(int(x) for x in re.findall(r"\d+", version))


def newest_kernel_package() -> str:
    """The newest `linux-image-<version>-amd64-unsigned` apt knows (stock flavour: not cloud, not rt)."""
    override = os.environ.get("HIL_KERNEL_PACKAGE")
    if override:
        return override
    if shutil.which("apt-cache") is None:
        raise VmError("apt-cache not found: the guest kernel comes from Debian (set HIL_KERNEL_PACKAGE "
                      "or put an unpacked kernel in hil_tests/.cache/kernel/)")

    def search() -> list[str]:
        res = subprocess.run(["apt-cache", "search", "--names-only", "linux-image-.*-amd64-unsigned"],
                             capture_output=True, text=True, timeout=120)
        versions = []
        for line in res.stdout.splitlines():
            m = _FLAVOUR_RE.match(line)
            if m and not m.group(1).endswith(("-cloud", "-rt")):
                versions.append(m.group(1))
        return versions

    versions = search()
    if not versions and _apt_allowed():
        subprocess.run(["apt-get", "update", "-qq"], capture_output=True, timeout=600)
        versions = search()
    if not versions:
        raise VmError("no linux-image-*-amd64-unsigned package known to apt (run apt-get update)")
    return f"linux-image-{max(versions, key=_version_key)}-amd64-unsigned"


@dataclass
class Kernel:
    package: str
    root: Path
    version: str
    vmlinuz: Path
    moddir: Path
    index: dict[str, Path] = field(default_factory=dict)
    builtin: set[str] = field(default_factory=set)

    def module(self, name: str) -> Path | None:
        return self.index.get(name.replace("-", "_"))

    def has(self, name: str) -> bool:
        name = name.replace("-", "_")
        return name in self.index or name in self.builtin


def _load_kernel_tree(package: str, root: Path) -> Kernel:
    vmlinuzes = sorted((root / "boot").glob("vmlinuz-*"))
    if not vmlinuzes:
        raise VmError(f"{root}: no boot/vmlinuz-* in the unpacked {package}")
    version = vmlinuzes[-1].name[len("vmlinuz-"):]
    for base in (root / "lib" / "modules" / version, root / "usr" / "lib" / "modules" / version):
        if base.is_dir():
            moddir = base
            break
    else:
        raise VmError(f"{root}: no lib/modules/{version} in the unpacked {package}")
    index: dict[str, Path] = {}
    for path in moddir.rglob("*.ko*"):
        name = path.name.split(".ko")[0].replace("-", "_")
        index[name] = path
    builtin: set[str] = set()
    if (moddir / "modules.builtin").exists():
        for line in (moddir / "modules.builtin").read_text().splitlines():
            builtin.add(line.rsplit("/", 1)[-1].split(".ko")[0].replace("-", "_"))
    return Kernel(package, root, version, vmlinuzes[-1], moddir, index, builtin)


def fetch_kernel(cache: Path) -> Kernel:
    """The unpacked stock kernel: from the cache, else `apt-get download` + `dpkg -x` (once)."""
    kroot = cache / "kernel"
    kroot.mkdir(parents=True, exist_ok=True)
    override = os.environ.get("HIL_KERNEL_PACKAGE")
    cached = sorted((p for p in kroot.iterdir() if (p / ".complete").exists()),
                    key=lambda p: _version_key(p.name))
    if override:
        cached = [p for p in cached if p.name == override]
    if cached:
        return _load_kernel_tree(cached[-1].name, cached[-1])
    package = newest_kernel_package()
    if "-cloud-" in package:
        raise VmError(f"{package}: the cloud flavour has no CAN; use the stock -amd64 kernel")
    for tool, pkg in (("apt-get", "apt"), ("dpkg", "dpkg")):
        if shutil.which(tool) is None:
            raise VmError(f"{tool} not found (needed to fetch {package}): install {pkg}")
    dl = cache / "download"
    dl.mkdir(exist_ok=True)
    debs = list(dl.glob(f"{package}_*.deb"))
    if not debs:
        log(f"apt-get download {package} (about 70 MB, once)")
        t0 = time.monotonic()
        try:
            res = subprocess.run(["apt-get", "download", "-q", package], cwd=dl, capture_output=True,
                                 text=True, timeout=1200)
        except subprocess.TimeoutExpired as exc:
            raise VmError(f"apt-get download {package} timed out after 1200 s") from exc
        if res.returncode != 0:
            tail = (res.stderr or res.stdout).strip().splitlines()[-1:] or ["?"]
            raise VmError(f"apt-get download {package} failed: {tail[0]}")
        log(f"downloaded in {time.monotonic() - t0:.0f} s")
        debs = list(dl.glob(f"{package}_*.deb"))
        if not debs:
            raise VmError(f"apt-get download {package} left no .deb in {dl}")
    target = kroot / package
    if target.exists():
        shutil.rmtree(target)
    log(f"dpkg -x {debs[0].name}")
    res = subprocess.run(["dpkg", "-x", str(debs[0]), str(target)], capture_output=True, text=True,
                         timeout=600)
    if res.returncode != 0:
        raise VmError(f"dpkg -x {debs[0].name} failed: {res.stderr.strip()}")
    kernel = _load_kernel_tree(package, target)
    for name in (*BOOT_MODULES, *CAN_MODULES):
        if not kernel.has(name):
            raise VmError(f"{package} has no module {name} (CONFIG_CAN_VCAN / 9P missing?)")
    (target / ".complete").write_text(package + "\n")
    debs[0].unlink()  # the unpacked tree is the cache; the .deb is not needed again
    return kernel


def module_bytes(path: Path) -> bytes:
    data = path.read_bytes()
    if path.name.endswith(".xz"):
        return lzma.decompress(data)
    if path.name.endswith(".gz"):
        return gzip.decompress(data)
    if path.name.endswith(".zst"):
        zstd = ensure_tool("zstd", "zstd")
        return subprocess.run([zstd, "-dc"], input=data, capture_output=True, check=True, timeout=60).stdout
    return data


_DEPENDS_RE = re.compile(rb"(?:^|\x00)depends=([A-Za-z0-9_,\-]*)\x00")


def module_depends(data: bytes) -> list[str]:
    m = _DEPENDS_RE.search(data)
    if not m or not m.group(1):
        return []
    return [d.decode().replace("-", "_") for d in m.group(1).split(b",") if d]


def resolve_modules(kernel: Kernel, wanted: Sequence[str]) -> list[tuple[str, bytes]]:
    """The modules in `wanted` and their dependencies, each after what it depends on."""
    order: list[tuple[str, bytes]] = []
    done: set[str] = set()

    def visit(name: str, chain: tuple[str, ...]) -> None:
        name = name.replace("-", "_")
        if name in done:
            return
        if name in chain:
            raise VmError(f"module dependency cycle: {' -> '.join((*chain, name))}")
        path = kernel.module(name)
        if path is None and name in kernel.builtin:
            done.add(name)  # built into the kernel: nothing to load
            return
        if path is None:
            needed_by = chain[-1] if chain else "-"
            raise VmError(f"{kernel.package}: module {name} not found (needed by {needed_by})")
        data = module_bytes(path)
        for dep in module_depends(data):
            visit(dep, (*chain, name))
        done.add(name)
        order.append((name, data))

    for name in wanted:
        visit(name, ())
    return order


# ----------------------------------------------------------------------------------------- initramfs
class NewcArchive:
    """A minimal writer for the newc ("070701") cpio format the kernel unpacks as initramfs."""

    def __init__(self) -> None:
        self.buf = io.BytesIO()
        self.ino = 1

    def _entry(self, name: str, mode: int, data: bytes = b"", rdev: tuple[int, int] = (0, 0)) -> None:
        nlink = 2 if stat.S_ISDIR(mode) else 1
        fields = [self.ino, mode, 0, 0, nlink, 0, len(data), 0, 0, rdev[0], rdev[1], len(name) + 1, 0]
        self.ino += 1
        header = b"070701" + b"".join(f"{v:08X}".encode() for v in fields)
        self.buf.write(header + name.encode() + b"\x00")
        self.buf.write(b"\x00" * (-self.buf.tell() % 4))
        self.buf.write(data)
        self.buf.write(b"\x00" * (-self.buf.tell() % 4))

    def dir(self, name: str) -> None:
        self._entry(name, stat.S_IFDIR | 0o755)

    def file(self, name: str, data: bytes, mode: int = 0o644) -> None:
        self._entry(name, stat.S_IFREG | mode, data)

    def symlink(self, name: str, target: str) -> None:
        self._entry(name, stat.S_IFLNK | 0o777, target.encode())

    def chardev(self, name: str, major: int, minor: int) -> None:
        self._entry(name, stat.S_IFCHR | 0o600, rdev=(major, minor))

    def finish(self) -> bytes:
        self._entry("TRAILER!!!", 0)
        self.buf.write(b"\x00" * (-self.buf.tell() % 512))
        return self.buf.getvalue()


INIT_SCRIPT = """#!/bin/busybox sh
# initramfs /init of the hil_tests guest: mount the host root over 9p and hand over to the guest script.
B=/bin/busybox
$B mount -t proc proc /proc
$B mount -t sysfs sys /sys
$B mount -t devtmpfs dev /dev
fail() { echo "HIL-INIT: FAILED: $*"; echo o > /proc/sysrq-trigger; $B sleep 30; }
for m in $($B cat /modules/order); do
  $B insmod /modules/$m.ko || fail "insmod $m"
done
guest=""; for a in $($B cat /proc/cmdline); do case "$a" in hil.guest=*) guest="${a#hil.guest=}";; esac; done
opts="trans=virtio,version=9p2000.L,msize=${HIL_MSIZE:-262144}"
for a in $($B cat /proc/cmdline); do case "$a" in hil.9p=*) opts="$opts,${a#hil.9p=}";; esac; done
$B mount -t 9p -o "$opts" hostroot /newroot || fail "mount 9p hostroot ($opts)"
[ -x "/newroot$guest" ] || [ -f "/newroot$guest" ] || fail "guest script $guest not on the host tree"
$B mount --move /dev /newroot/dev
$B umount /sys
$B umount /proc
exec $B switch_root /newroot /bin/sh "$guest"
"""


def build_initramfs(kernel: Kernel, cache: Path, busybox: str) -> Path:
    """The cached initramfs for this kernel (rebuilt when this file or busybox changes)."""
    digest = hashlib.sha256((INIT_SCRIPT + kernel.version + str(os.path.getsize(busybox))).encode())
    stamp = f"{kernel.version}-{digest.hexdigest()[:12]}"
    out = cache / f"initrd-{stamp}.gz"
    if out.exists():
        return out
    mods = resolve_modules(kernel, BOOT_MODULES)
    arc = NewcArchive()
    for d in ("bin", "dev", "proc", "sys", "newroot", "modules"):
        arc.dir(d)
    arc.chardev("dev/console", 5, 1)
    arc.chardev("dev/null", 1, 3)
    arc.file("bin/busybox", Path(busybox).read_bytes(), 0o755)
    arc.symlink("bin/sh", "busybox")
    arc.file("init", INIT_SCRIPT.encode(), 0o755)
    for name, data in mods:
        arc.file(f"modules/{name}.ko", data)
    arc.file("modules/order", ("\n".join(n for n, _ in mods) + "\n").encode())
    tmp = out.with_suffix(".tmp")
    tmp.write_bytes(gzip.compress(arc.finish(), compresslevel=6))
    tmp.replace(out)
    for old in cache.glob("initrd-*.gz"):
        if old != out:
            old.unlink()
    log(f"initramfs {out.name}: busybox + {len(mods)} modules ({', '.join(n for n, _ in mods)})")
    return out


def prepare_can_modules(kernel: Kernel, cache: Path) -> Path:
    """Uncompressed CAN modules on the host tree, with their load order, for the guest script."""
    moddir = cache / f"can-modules-{kernel.version}"
    if (moddir / "order").exists():
        return moddir
    tmp = cache / f"can-modules-{kernel.version}.tmp"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    mods = resolve_modules(kernel, CAN_MODULES)
    for name, data in mods:
        (tmp / f"{name}.ko").write_bytes(data)
    (tmp / "order").write_text("\n".join(n for n, _ in mods) + "\n")
    tmp.replace(moddir)
    return moddir


# --------------------------------------------------------------------------------------------- guest
@dataclass
class GuestResult:
    returncode: int
    output: str
    boot_s: float | None  # qemu start until the guest script runs on the host tree
    vcan_s: float | None  # qemu start until vcan0 is up
    total_s: float
    job: Path
    console_tail: list[str]


@dataclass
class Prepared:
    qemu: str
    kernel: Kernel
    initrd: Path
    can_modules: Path
    prepare_s: float


def prepare(cache: Path | None = None) -> Prepared:
    """Everything the guest needs, fetched or built once and cached (takes a file lock)."""
    t0 = time.monotonic()
    cache = cache or cache_dir()
    cache.mkdir(parents=True, exist_ok=True)
    qemu = ensure_tool("qemu-system-x86_64", "qemu-system-x86")
    busybox = find_static_busybox()
    with open(cache / ".lock", "w") as lockfh:
        fcntl.flock(lockfh, fcntl.LOCK_EX)
        kernel = fetch_kernel(cache)
        initrd = build_initramfs(kernel, cache, busybox)
        can_modules = prepare_can_modules(kernel, cache)
    return Prepared(qemu, kernel, initrd, can_modules, time.monotonic() - t0)


def _new_job(cache: Path) -> Path:
    jobs = cache / "jobs"
    jobs.mkdir(parents=True, exist_ok=True)
    old = sorted(jobs.iterdir(), key=lambda p: p.stat().st_mtime)
    for stale in old[:-8]:
        shutil.rmtree(stale, ignore_errors=True)
    job = jobs / f"{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}"
    job.mkdir()
    return job


def _check_path(p: Path, what: str) -> None:
    if re.search(r"[\s'\"\\$`]", str(p)):
        raise VmError(f"{what} {p}: the guest kernel command line cannot carry spaces or quotes in paths")


def run_in_guest(
    command: Sequence[str],
    cwd: Path = REPO_ROOT,
    env: dict[str, str] | None = None,
    run_timeout: float = DEFAULT_RUN_TIMEOUT,
    boot_timeout: float = DEFAULT_BOOT_TIMEOUT,
    shutdown_timeout: float = DEFAULT_SHUTDOWN_TIMEOUT,
    memory_mb: int = 1536,
    cpus: int = 2,
    echo: bool = True,
    prepared: Prepared | None = None,
) -> GuestResult:
    """Boot the guest, run `command` (in `cwd`, on the host's tree) with vcan0 up, return its result."""
    prep = prepared or prepare()
    cache = cache_dir()
    job = _new_job(cache)
    for p, what in ((GUEST_SCRIPT, "guest script"), (job, "job folder"), (Path(cwd), "working folder"),
                    (prep.can_modules, "module folder")):
        _check_path(p.resolve(), what)
    guest_env = {k: v for k, v in os.environ.items() if k.startswith(PASS_ENV_PREFIXES)}
    guest_env.update(env or {})
    guest_env.update(HIL_IN_GUEST="1", HIL_CAN_MODULES=str(prep.can_modules),
                     HIL_CWD=str(Path(cwd).resolve()), HIL_RUN_TIMEOUT=str(int(run_timeout)))
    (job / "env").write_text("".join(f"export {k}={shlex.quote(v)}\n" for k, v in sorted(guest_env.items())))
    (job / "cmd.sh").write_text(shlex.join(command) + "\n")
    ninep = os.environ.get("HIL_9P_OPTS", "cache=loose")
    append = (f"console=ttyS0 panic=-1 loglevel=3 mitigations=off hil.guest={GUEST_SCRIPT} hil.job={job}"
              + (f" hil.9p={ninep}" if ninep else ""))
    qemu_cmd = [
        prep.qemu, "-accel", "tcg", "-cpu", os.environ.get("HIL_QEMU_CPU", "max"), "-m", str(memory_mb),
        "-smp", str(cpus),
        "-nodefaults", "-no-user-config", "-display", "none", "-serial", "stdio", "-nic", "none",
        "-no-reboot", "-kernel", str(prep.kernel.vmlinuz), "-initrd", str(prep.initrd), "-append", append,
        "-virtfs", "local,path=/,mount_tag=hostroot,security_model=passthrough,id=hostroot,multidevs=remap",
    ]
    (job / "qemu.cmd").write_text(shlex.join(qemu_cmd) + "\n")
    t0 = time.monotonic()
    proc = subprocess.Popen(qemu_cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, start_new_session=True)
    lines: queue.Queue[str | None] = queue.Queue()
    console_tail: list[str] = []

    def reader() -> None:
        assert proc.stdout is not None
        with open(job / "console.log", "w", encoding="utf-8", errors="replace") as clog:
            for raw in proc.stdout:
                text = raw.decode("utf-8", "replace").rstrip("\r\n").replace("\r", "")
                clog.write(text + "\n")
                clog.flush()
                lines.put(text)
        lines.put(None)

    threading.Thread(target=reader, daemon=True).start()
    boot_s: float | None = None
    vcan_s: float | None = None
    done_s: float | None = None
    failure: str | None = None
    deadline = t0 + boot_timeout
    phase = "boot"
    try:
        while True:
            now = time.monotonic()
            if now > deadline:
                failure = {"boot": f"the guest did not boot within {boot_timeout:.0f} s",
                           "run": f"the command did not finish within {run_timeout:.0f} s",
                           "shutdown": f"the guest did not power off within {shutdown_timeout:.0f} s"}[phase]
                break
            try:
                text = lines.get(timeout=min(1.0, max(0.05, deadline - now)))
            except queue.Empty:
                continue
            if text is None:  # qemu exited
                break
            console_tail = (console_tail + [text])[-40:]
            if text.startswith("HIL-GUEST: up"):
                boot_s = time.monotonic() - t0
                phase, deadline = "run", time.monotonic() + run_timeout + 60
            elif text.startswith("HIL-GUEST: vcan0 up"):
                vcan_s = time.monotonic() - t0
            elif text.startswith("HIL-GUEST: done"):
                done_s = time.monotonic() - t0
                phase, deadline = "shutdown", time.monotonic() + shutdown_timeout
            elif text.startswith(("HIL-GUEST: FAILED", "HIL-INIT: FAILED")):
                failure = text.split("FAILED: ", 1)[-1]
                phase, deadline = "shutdown", min(deadline, time.monotonic() + shutdown_timeout)
            elif echo and text.startswith("HIL-OUT: "):
                print(text[len("HIL-OUT: "):], flush=True)
            elif "Kernel panic" in text and done_s is None:
                failure = f"guest kernel panic: {text}"
    finally:
        if proc.poll() is None:
            try:
                proc.wait(timeout=2 if failure else shutdown_timeout)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, 9)
                proc.wait(timeout=10)
    total = time.monotonic() - t0
    rc_file, out_file = job / "rc", job / "output.log"
    output = out_file.read_text(errors="replace") if out_file.exists() else ""
    if rc_file.exists():
        rc = int(rc_file.read_text().strip() or "1")
    else:
        why = failure or f"qemu exited with {proc.returncode} before the command finished"
        tail = "\n  ".join(console_tail[-15:])
        raise VmError(f"{why} (console: {job / 'console.log'})\n  {tail}")
    if failure and phase != "shutdown":
        log(f"warning: {failure}")
    return GuestResult(rc, output, boot_s, vcan_s, total, job, console_tail)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m hil_tests.vm.runner",
        description="Run a command inside a throw-away QEMU guest (Debian stock kernel, host root over 9p) "
                    "that has vcan0 up. Exit code: the command's.")
    parser.add_argument("--prepare-only", action="store_true", help="fetch and build, do not boot")
    parser.add_argument("--boot-timeout", type=float, default=DEFAULT_BOOT_TIMEOUT, metavar="S")
    parser.add_argument("--run-timeout", type=float, default=DEFAULT_RUN_TIMEOUT, metavar="S")
    parser.add_argument("--shutdown-timeout", type=float, default=DEFAULT_SHUTDOWN_TIMEOUT, metavar="S")
    parser.add_argument("--memory", type=int, default=1536, metavar="MB")
    parser.add_argument("--cpus", type=int, default=2)
    parser.add_argument("--cwd", type=Path, default=REPO_ROOT, help="working folder in the guest (host path)")
    parser.add_argument("--env", action="append", default=[], metavar="VAR=VALUE")
    parser.add_argument("-q", "--quiet", action="store_true", help="do not echo the command's output")
    parser.add_argument("command", nargs="*", help="the command (after --)")
    args = parser.parse_args(argv)
    try:
        env = {}
        for item in args.env:
            if "=" not in item:
                parser.error(f"--env {item}: expected VAR=VALUE")
            k, v = item.split("=", 1)
            env[k] = v
        prep = prepare()
        log(f"kernel {prep.kernel.version}, initramfs {prep.initrd.name} (ready in {prep.prepare_s:.1f} s)")
        if args.prepare_only:
            return 0
        if not args.command:
            parser.error("no command given (python -m hil_tests.vm.runner -- COMMAND ...)")
        res = run_in_guest(args.command, cwd=args.cwd, env=env, run_timeout=args.run_timeout,
                           boot_timeout=args.boot_timeout, shutdown_timeout=args.shutdown_timeout,
                           memory_mb=args.memory, cpus=args.cpus, echo=not args.quiet, prepared=prep)
    except VmError as exc:
        log(f"error: {exc}")
        return 3
    fmt = lambda v: "?" if v is None else f"{v:.1f} s"  # noqa: E731
    log(f"guest: boot {fmt(res.boot_s)}, vcan0 {fmt(res.vcan_s)}, total {fmt(res.total_s)}, "
        f"exit {res.returncode} (job {res.job})")
    return res.returncode


if __name__ == "__main__":
    sys.exit(main())
