#!/bin/sh
# PID 1 of the hil_tests guest, running on the host's own file tree (mounted over 9p by the initramfs).
# Mounts what a Linux userland needs, loads the CAN modules, creates vcan0, runs the job's command in the
# project folder with a timeout, writes its exit code and output into the job folder, powers off.
export PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
say() { echo "HIL-GUEST: $*" > /dev/console; }
off() { sync; echo o > /proc/sysrq-trigger; sleep 30; }
fail() { say "FAILED: $*"; off; }
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t tmpfs -o mode=755 run /run
mkdir -p /dev/shm /dev/pts /run/tmp
chmod 1777 /run/tmp
mount -t tmpfs -o mode=1777 shm /dev/shm
mount -t devpts devpts /dev/pts
say "up $(cut -d' ' -f1 /proc/uptime)"
JOB=""
for a in $(cat /proc/cmdline); do case "$a" in hil.job=*) JOB="${a#hil.job=}";; esac; done
[ -n "$JOB" ] && [ -f "$JOB/env" ] || fail "no job folder on the kernel command line"
. "$JOB/env"
BB=$(command -v busybox || echo /bin/busybox)
for m in $(cat "$HIL_CAN_MODULES/order"); do
  "$BB" insmod "$HIL_CAN_MODULES/$m.ko" || fail "insmod $m"
done
ip link set lo up || fail "ip link set lo up"
ip link add dev vcan0 type vcan || fail "ip link add dev vcan0 type vcan"
ip link set up vcan0 || fail "ip link set up vcan0"
# a second bus, so that a test can start a process on it while another run uses vcan0
ip link add dev vcan1 type vcan && ip link set up vcan1
say "vcan0 up $(cut -d' ' -f1 /proc/uptime)"
export HOME=/root TMPDIR=/run/tmp LANG=C.UTF-8 LC_ALL=C.UTF-8
cd "$HIL_CWD" || fail "cd $HIL_CWD"
( timeout -k 10 "${HIL_RUN_TIMEOUT:-600}" sh "$JOB/cmd.sh" < /dev/null; echo $? > "$JOB/rc.tmp" ) 2>&1 \
  | tee "$JOB/output.log" | sed -u 's/^/HIL-OUT: /' > /dev/console
mv "$JOB/rc.tmp" "$JOB/rc" || fail "no exit code written"
say "done rc=$(cat "$JOB/rc") $(cut -d' ' -f1 /proc/uptime)"
off
