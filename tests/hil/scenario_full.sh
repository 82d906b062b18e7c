#!/bin/sh
# HIL scenario: the daemon under test on real SocketCAN, with can-utils as its peers.
#
#   scenario_full.sh prepare OUTDIR   host: `estimator sim` writes the drive (candump log) and
#                                     its truth
#   scenario_full.sh guest OUTDIR     VM or gateway (HIL_CHANNEL, default vcan0): canplayer
#                                     plays the drive in real time to `estimator run`
#                                     (socketcan, kernel receive filters) while candump -l
#                                     records; faults: error frames, link down/up, a one-frame
#                                     txqueue under a cangen flood; then the FD variant
#                                     (tests/hil/fd_config.py makes its config)
#   scenario_full.sh verify OUTDIR    host: tests/hil/verify.py decodes the recordings with
#                                     cantools and compares them with the truth
#
# Every step appends "<name> <unix time>" to OUTDIR/events.txt for verify.py.
# HIL_KERNELS=aot (default) builds the kernels ahead of time in the prepare phase and the daemon
# runs on them (the gateway's way, systemd/estimator@.service); HIL_KERNELS=jit compiles at start.
# HIL_MANEUVER (default tests/hil/weave.yaml) and HIL_SEED (default 3) choose the drive; HIL_FD=0
# leaves out the CAN FD part (a gateway without an FD controller); HIL_DAEMON is the daemon's
# command before its arguments (default: "$HIL_PYTHON -m estimator run").
set -u
phase=$1
out=$(cd "$2" && pwd) || exit 2
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
py=${HIL_PYTHON:-python3}
config=${HIL_CONFIG:-config/service.yaml}       # relative to the checkout, or absolute

case "$phase" in
prepare)
    set -e
    cd "$repo"
    # the weave of the service's virtual-bus test (same frames, same seed: same bounds)
    "$py" -m estimator sim --maneuver "${HIL_MANEUVER:-$here/weave.yaml}" --seed "${HIL_SEED:-3}" \
        --log "$out/drive.log" --truth "$out/truth.csv"
    echo "$config" >"$out/config.txt"           # the guest and verify.py read it from here
    # the kernels ahead of time, as a gateway installs them (systemd unit: ESTIMATOR_KERNELS=aot),
    # traced with the configs the guest runs (their DBCs size some kernels' records): under the
    # VM's emulated CPU the JIT takes minutes to compile them at start
    rm -rf "$out/aot"
    if [ "${HIL_KERNELS:-aot}" = aot ]; then
        configs="--config $config"
        if [ "${HIL_FD:-1}" != 0 ]; then
            "$py" "$here/fd_config.py" "$config" "$out/service-fd.yaml"
            configs="$configs --config $out/service-fd.yaml"
        fi
        # shellcheck disable=SC2086  # two words per config
        "$py" -m estimator.aot.build --out "$out/aot" $configs
    fi
    exit 0 ;;
verify)
    exec "$py" "$here/verify.py" check "$out" ;;
guest) ;;
*)
    echo "usage: scenario_full.sh prepare|guest|verify OUTDIR" >&2; exit 2 ;;
esac

if [ -f "$out/aot/kernels.json" ]; then          # the build of the prepare phase
    export ESTIMATOR_KERNELS=aot ESTIMATOR_AOT_DIR="$out/aot"
fi
ch=${HIL_CHANNEL:-vcan0}
ev="$out/events.txt"
: >"$ev"
[ "${HIL_IN_VM:-0}" = 1 ] && echo "in-vm $(date +%s.%N)" >>"$ev"   # verify.py: VM thresholds
event() { echo "$1 $(date +%s.%N)" >>"$ev"; echo "full: $(date +%T.%N | cut -c1-12) $1"; }
fails=0
bad() { echo "full: FAIL $*"; fails=$((fails + 1)); }
logif=$(awk 'NR==1{print $2}' "$out/drive.log")     # interface name written by estimator sim

# The daemon's scheduling.  In the VM it runs at SCHED_FIFO HIL_RT_PRIO (default 20), as the
# real-time drop-in of docs/service.md would run it on a gateway: the emulated CPU is scarce,
# and at normal priority the recorder (candump -l, every frame to the 9p share) and canplayer
# take it from the daemon at random.  HIL_RT_PRIO=0: normal scheduling (the default off the VM).
prio=${HIL_RT_PRIO-$([ "${HIL_IN_VM:-0}" = 1 ] && echo 20)}
rt=""
if [ -n "$prio" ] && [ "$prio" != 0 ]; then
    if command -v chrt >/dev/null && chrt -f "$prio" true 2>/dev/null; then
        rt="chrt -f $prio"; echo "daemon-fifo-$prio $(date +%s.%N)" >>"$ev"
    else
        echo "full: chrt -f $prio refused; the daemon runs at normal priority"
    fi
fi

# start_daemon CONFIG NAME: `estimator run` in the background, recording with candump -l into
# OUTDIR/rec-NAME (error frames included: error mask FFFFFFFF); waits for its first EST_STATUS.
start_daemon() {
    mkdir -p "$out/rec-$2"
    (cd "$out/rec-$2" && exec candump -D -l "$ch,0:0,#FFFFFFFF") >/dev/null 2>&1 &
    dump=$!
    event "$2-start"
    $rt ${HIL_DAEMON:-"$py" -m estimator run} --interface socketcan --channel "$ch" --config "$1" \
        >"$out/daemon-$2.log" 2>&1 &
    daemon=$!
    if timeout 120 candump -n 1 "$ch,305:7FF,30A:7FF" >/dev/null 2>&1; then
        event "$2-ready"
    else
        bad "$2: no EST_STATUS from the daemon within 120 s"; tail -20 "$out/daemon-$2.log"
    fi
    for f in fil sff eff all err; do
        cp "/proc/net/can/rcvlist_$f" "$out/rcvlist_$f-$2.txt" 2>/dev/null
    done
}
# stop_daemon NAME: SIGTERM; it must exit 0 within 20 s (the VM runs Python ~10x slower)
stop_daemon() {
    event "$1-sigterm"
    kill -TERM "$daemon" 2>/dev/null
    i=0
    while kill -0 "$daemon" 2>/dev/null && [ $i -lt 200 ]; do sleep 0.1; i=$((i + 1)); done
    if kill -0 "$daemon" 2>/dev/null; then
        bad "$1: daemon still running 20 s after SIGTERM"; kill -KILL "$daemon"
    fi
    wait "$daemon"; rc=$?
    echo "$rc" >"$out/daemon-$1.rc"
    event "$1-exited"
    [ "$rc" = 0 ] || bad "$1: daemon exit code $rc"
    sleep 0.2
    kill -TERM "$dump" 2>/dev/null; wait "$dump" 2>/dev/null
}
play() {  # play NAME: the drive in real time, from the first frame's timestamp on
    event "$1-play"
    canplayer -I "$out/drive.log" "$ch=$logif" || bad "$1: canplayer exit code $?"
    event "$1-played"
}

# ---- 1. classic outputs: the drive, error frames during it, then link and queue faults ------
cd "$repo"                                      # config.txt may be relative to the checkout
# a config that asks for FD outputs needs the FD MTU from the start
if sed -n '/^outputs:/,/^[^ #]/p' "$(cat "$out/config.txt")" | grep -q '^ *fd: *true'; then
    case "$ch" in vcan*) ip link set "$ch" down && ip link set "$ch" mtu 72 && ip link set "$ch" up ;; esac
fi
start_daemon "$(cat "$out/config.txt")" classic
( sleep 4; for i in 1 2 3; do                       # controller error frames (RX warning)
      echo "error-frame $(date +%s.%N)" >>"$ev"; cansend "$ch" 20000004#0004000000000000
      sleep 0.5; done ) &
errs=$!
play classic
wait $errs

sleep 1
ip link set "$ch" down                                 # events after the fact: the link
event link-down                                        # is down at link-down for sure
sleep 2
event link-up-cmd
ip link set "$ch" up
event link-up
sleep 6                                                 # reopen backoff is at most 5 s

event flood-start
"$here/txqueue.sh" "$ch" full >"$out/txqueue-full.txt" 2>&1 || bad "txqueue.sh full failed"
cangen "$ch" -g 0 -i -I 7FF -L 8 >/dev/null 2>&1 &     # two writers keep the one slot taken
flood1=$!
cangen "$ch" -g 0 -i -I 7FE -L 8 >/dev/null 2>&1 &
flood2=$!
sleep 3
kill $flood1 $flood2; wait $flood1 $flood2 2>/dev/null
cat "$out/txqueue-full.txt"
tc -s qdisc show dev "$ch" | tr '\n' ' ' >"$out/txqueue-after.txt"; echo >>"$out/txqueue-after.txt"
"$here/txqueue.sh" "$ch" normal >/dev/null 2>&1
event flood-end
sleep 2
stop_daemon classic

# ---- 2. CAN FD variant of the outputs (vcan at mtu 72) -----------------------------------
if [ "${HIL_FD:-1}" = 0 ]; then
    event fd-skipped
    echo "full: guest part done without FD, $fails failure(s); daemon log: $out/daemon-classic.log"
    [ "$fails" = 0 ]; exit
fi
case "$ch" in vcan*)
    ip link set "$ch" down && ip link set "$ch" mtu 72 && ip link set "$ch" up ;;
esac
"$py" "$here/fd_config.py" "$(cat "$out/config.txt")" "$out/service-fd.yaml" \
    || bad "fd: cannot write the FD variant of the config"
start_daemon "$out/service-fd.yaml" fd
play fd
sleep 1
stop_daemon fd

echo "full: guest part done, $fails failure(s); daemon logs: $out/daemon-*.log"
[ "$fails" = 0 ]
