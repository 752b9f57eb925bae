#!/bin/bash
# Exercises the real SocketCAN backend on vcan interfaces by booting a Debian kernel under qemu:
# our build machines' kernel has no AF_CAN, but Debian's linux-image-amd64 ships can, can_raw
# and vcan as modules. Builds a throw-away initramfs (static busybox, the CAN modules, iproute2
# and can-utils if present, and vcan_check with its shared libraries and ld.so), boots it, and
# passes when the guest prints "VCAN_CHECK: PASS".
#
# Usage: run_vcan_qemu.sh VCAN_CHECK_BINARY
# Exit codes: 0 pass, 1 fail, 77 skipped (qemu, a kernel with vcan.ko or busybox missing).
# Environment: ANIM_QEMU_KERNEL=/path/vmlinuz-VER (default: newest /boot/vmlinuz-* that has
# vcan.ko under ANIM_QEMU_MODULES or /lib/modules/VER), ANIM_QEMU_TIMEOUT (s, default 240).
# Needs: apt-get install qemu-system-x86 linux-image-amd64 busybox-static (cpio or busybox cpio,
# gzip; iproute2 for the ENOBUFS check; can-utils for the canplayer/candump checks).
set -u

skip() {
  echo "run_vcan_qemu: SKIP: $*"
  exit 77
}
fail() {
  echo "run_vcan_qemu: FAIL: $*"
  exit 1
}

[ $# -eq 1 ] || fail "usage: $0 VCAN_CHECK_BINARY"
check_bin=$1
[ -x "$check_bin" ] || fail "$check_bin is not an executable"

qemu=$(command -v qemu-system-x86_64) || skip "qemu-system-x86_64 not installed (apt-get install qemu-system-x86)"
[ "$(uname -m)" = x86_64 ] || skip "host is $(uname -m), the guest kernel is x86_64"

find_mod() { # DIR NAME -> path of NAME.ko[.xz|.zst]
  find "$1" -name "$2.ko" -o -name "$2.ko.xz" -o -name "$2.ko.zst" 2>/dev/null | head -n 1
}

kernel=${ANIM_QEMU_KERNEL:-}
moddir=${ANIM_QEMU_MODULES:-}
if [ -z "$kernel" ]; then
  for k in $(ls -1 /boot/vmlinuz-* 2>/dev/null | sort -V -r); do
    v=${k#/boot/vmlinuz-}
    d=${moddir:-/lib/modules/$v}
    if [ -r "$k" ] && [ -n "$(find_mod "$d" vcan)" ]; then
      kernel=$k
      moddir=$d
      break
    fi
  done
fi
[ -n "$kernel" ] || skip "no readable /boot/vmlinuz-* with vcan.ko in /lib/modules (apt-get install linux-image-amd64)"
[ -r "$kernel" ] || skip "$kernel is not readable"
if [ -z "$moddir" ]; then moddir=/lib/modules/${kernel##*/vmlinuz-}; fi
[ -n "$(find_mod "$moddir" vcan)" ] || skip "no vcan.ko under $moddir"

busybox=$(command -v busybox) || skip "busybox not installed (apt-get install busybox-static)"
if command -v cpio >/dev/null; then
  cpio_cmd=(cpio --quiet -o -H newc)
else
  cpio_cmd=("$busybox" cpio -o -H newc)
fi

work=$(mktemp -d "${TMPDIR:-/tmp}/anim-vcan-qemu.XXXXXX") || fail "mktemp"
[ -n "${ANIM_QEMU_KEEP:-}" ] || trap 'rm -rf "$work"' EXIT
root=$work/root
mkdir -p "$root"/{bin,sbin,proc,sys,dev,tmp,lib/modules,usr/bin,usr/sbin}

# Copies an executable and every shared library it needs (with ld.so) to the same paths.
bundle() {
  local src=$1 dst=$2
  mkdir -p "$root$(dirname "$dst")"
  cp -L "$src" "$root$dst" || return 1
  local lib
  for lib in $(ldd "$src" 2>/dev/null | grep -o '/[^ ]*' | sort -u); do
    [ -e "$root$lib" ] && continue
    mkdir -p "$root$(dirname "$lib")"
    cp -L "$lib" "$root$lib" || return 1
  done
}

bundle "$busybox" /bin/busybox || fail "copying busybox"
for a in sh mount insmod ip tc cat echo sleep poweroff mkdir ls dmesg; do
  ln -s busybox "$root/bin/$a"
done

# Modules, dependencies first (vcan needs can-dev; can-raw needs can).
mods=""
for m in can-dev vcan can can-raw sch_tbf; do
  p=$(find_mod "$moddir" "$m")
  if [ -z "$p" ]; then
    [ "$m" = sch_tbf ] && continue
    skip "$m.ko not found under $moddir"
  fi
  case $p in
    *.xz) xz -dc "$p" >"$root/lib/modules/$m.ko" || fail "xz $p" ;;
    *.zst) zstd -qdc "$p" >"$root/lib/modules/$m.ko" || fail "zstd $p" ;;
    *) cp "$p" "$root/lib/modules/$m.ko" ;;
  esac
  mods="$mods $m"
done

# iproute2 when available (its tc configures the qdisc that provokes ENOBUFS); busybox ip
# otherwise, which can add vcan links but not a tbf qdisc.
check_args="--tmp /tmp"
if command -v ip >/dev/null && command -v tc >/dev/null && [ -e "$root/lib/modules/sch_tbf.ko" ]; then
  rm "$root/bin/ip" "$root/bin/tc"
  bundle "$(command -v ip)" /sbin/ip || fail "copying ip"
  bundle "$(command -v tc)" /sbin/tc || fail "copying tc"
  have_tbf=1
  ipt=/sbin
else
  check_args="$check_args --no-tbf"
  have_tbf=0
  ipt=/bin
fi
for t in canplayer candump; do
  if p=$(command -v $t); then
    bundle "$p" "/usr/bin/$t" || fail "copying $t"
    check_args="$check_args --$t /usr/bin/$t"
  fi
done
bundle "$check_bin" /vcan_check || fail "copying $check_bin"

# Absolute paths: busybox sh runs its own applets in preference to \$PATH.
cat >"$root/init" <<EOF
#!/bin/sh
export PATH=/sbin:/bin:/usr/sbin:/usr/bin
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev
mount -t tmpfs tmp /tmp
for m in $mods; do insmod /lib/modules/\$m.ko || echo "VCAN_INIT: insmod \$m failed"; done
$ipt/ip link add dev vcan0 type vcan
$ipt/ip link add dev vcan1 type vcan
$ipt/ip link set dev vcan1 mtu 16
$ipt/ip link add dev vcan2 type vcan
$ipt/ip link add dev vcan3 type vcan
if [ $have_tbf = 1 ]; then
  $ipt/tc qdisc add dev vcan2 root tbf rate 20kbit burst 32 limit 64 || echo "VCAN_INIT: tc failed"
fi
for i in 0 1 2 3; do $ipt/ip link set dev vcan\$i up; done
$ipt/ip -d link show type vcan 2>/dev/null | grep -E '^[0-9]|mtu' | head -n 8
/vcan_check $check_args
echo "VCAN_RC=\$?"
poweroff -f
EOF
chmod +x "$root/init"

(cd "$root" && find . | "${cpio_cmd[@]}" | gzip -1) >"$work/initrd.gz" || fail "building the initramfs"

# TCG by default: it boots this small guest in ~6 s, while KVM nested in our CI VM hung in
# SeaBIOS for minutes. ANIM_QEMU_ACCEL=kvm to try it elsewhere.
accel=(-accel "${ANIM_QEMU_ACCEL:-tcg}")
echo "run_vcan_qemu: kernel $kernel, modules $moddir, accel ${accel[*]}, initramfs $(du -h "$work/initrd.gz" | cut -f1)"

out=$work/console.log
timeout "${ANIM_QEMU_TIMEOUT:-240}" "$qemu" "${accel[@]}" -m 512M -smp 1 -nographic -no-reboot \
  -nic none -kernel "$kernel" -initrd "$work/initrd.gz" \
  -append "console=ttyS0 panic=-1 ${ANIM_QEMU_QUIET-quiet} rdinit=/init" </dev/null >"$out" 2>&1
qrc=$?
# Guest output only (the kernel's boot messages are silenced by `quiet`).
tr -d '\r' <"$out" | grep -E '^(PASS|FAIL|SKIP|VCAN_|[0-9]+: vcan|    link/can)' || true
if grep -q '^VCAN_CHECK: PASS' <(tr -d '\r' <"$out"); then
  echo "run_vcan_qemu: PASS"
  exit 0
fi
echo "run_vcan_qemu: qemu exit code $qrc; last console lines:"
tr -d '\r' <"$out" | tail -n 30
fail "the guest did not report VCAN_CHECK: PASS"
