#!/bin/sh
# txqueue.sh CHANNEL full|normal: make the transmit queue of CHANNEL one frame deep and drain it
# at a real bus's pace, or restore it.  vcan has no bitrate and registers with "noqueue", so
# `ip link set txqueuelen 1` alone never fills: a tbf shaper at 500 kbit/s (about 3900 classic
# frames/s of 16-byte skbs) stands in for the bus, with a pfifo child whose limit defaults to
# the txqueuelen (1).  A writer that finds it full gets ENOBUFS, as on a saturated can0.
# On a real CAN interface only `txqueuelen` is changed.
set -eu
ch=$1
case "$2" in
full)
    ip link set "$ch" txqueuelen 1
    case "$ch" in vcan*)
        tc qdisc replace dev "$ch" root handle 1: tbf rate 500kbit burst 64 limit 16
        tc qdisc replace dev "$ch" parent 1:1 handle 10: pfifo ;;
    esac ;;
normal)
    case "$ch" in vcan*) tc qdisc del dev "$ch" root 2>/dev/null || true ;; esac
    case "$ch" in vcan*) ip link set "$ch" txqueuelen 0 ;; *) ip link set "$ch" txqueuelen 10 ;; esac ;;
*)
    echo "usage: txqueue.sh CHANNEL full|normal" >&2; exit 2 ;;
esac
tc -s qdisc show dev "$ch" | tr '\n' ' '; echo
