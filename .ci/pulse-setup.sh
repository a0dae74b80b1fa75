#!/usr/bin/env bash
# Installs and starts a PulseAudio loopback for the live-capture tests (docs/architecture.md section 8):
# a 48 kHz float32 null sink "aim_sink" as default sink, its monitor as default source, and a
# permanent low-latency reader of that monitor so an idle sink does not render seconds ahead.
# cpal's ALSA "default" device then plays into the sink and records from the monitor.
#
# Idempotent: packages are installed only when missing, and a daemon that already answers is
# reused (its sinks are checked and added if missing). Exits non-zero with one clear line when
# the server cannot be started. Run as root (CI and the dev machines are root).
#
# Clients find the server through /etc/pulse/client.conf.d/50-aim.conf (written here), so no
# environment variable is needed; PULSE_SERVER=unix:$AIM_PULSE_DIR/native works as well.
set -euo pipefail

AIM_PULSE_DIR="${AIM_PULSE_DIR:-/run/aim-pulse}"
SOCKET="$AIM_PULSE_DIR/native"
SINK=aim_sink
READER=aim_reader
SETTLE_S="${AIM_PULSE_SETTLE_S:-3}"

say() { echo "pulse-setup: $*"; }
die() {
    echo "pulse-setup: error: $*" >&2
    exit 1
}

# 1. Packages (skip apt entirely when all are present: no network needed on a second run).
# libasound2-dev and pkg-config are what cpal's ALSA backend needs to build at all.
PKGS=(pulseaudio pulseaudio-utils libasound2-plugins libasound2-dev pkg-config)
need=()
for p in "${PKGS[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || need+=("$p")
done
if ((${#need[@]})); then
    [ "$(id -u)" = 0 ] || die "need root to install ${need[*]}"
    say "installing ${need[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq || die "apt-get update failed"
    apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null || die "apt-get install ${need[*]} failed"
else
    say "packages present: ${PKGS[*]}"
fi

# 2. Client configuration: where the server is, and never autospawn a second daemon.
mkdir -p /etc/pulse/client.conf.d "$AIM_PULSE_DIR" || die "cannot create $AIM_PULSE_DIR"
cat >/etc/pulse/client.conf.d/50-aim.conf <<EOF
# Written by aim's .ci/pulse-setup.sh: the loopback server for the capture tests.
default-server = unix:$SOCKET
autospawn = no
EOF
say "client config /etc/pulse/client.conf.d/50-aim.conf -> unix:$SOCKET"

export PULSE_SERVER="unix:$SOCKET"
export XDG_RUNTIME_DIR="$AIM_PULSE_DIR"

alive() { timeout 5 pactl info >/dev/null 2>&1; }

# 3. The daemon: reuse one that answers, otherwise start it.
if alive; then
    say "server already running on $SOCKET: reusing it"
else
    # A stale socket or pid file from a killed daemon would make the new one refuse to start.
    rm -f "$SOCKET" "$AIM_PULSE_DIR/pulse/pid"
    cat >"$AIM_PULSE_DIR/aim.pa" <<EOF
load-module module-native-protocol-unix socket=$SOCKET auth-anonymous=1
load-module module-null-sink sink_name=$SINK rate=48000 format=float32le channels=2 sink_properties=device.description=aim-loopback
set-default-sink $SINK
set-default-source $SINK.monitor
EOF
    say "starting pulseaudio (as $(id -un), runtime dir $AIM_PULSE_DIR, log $AIM_PULSE_DIR/pulse.log)"
    pulseaudio --daemonize=yes --exit-idle-time=-1 --use-pid-file=yes -n \
        -F "$AIM_PULSE_DIR/aim.pa" --log-target="file:$AIM_PULSE_DIR/pulse.log" \
        || die "pulseaudio would not start (see $AIM_PULSE_DIR/pulse.log)"
    for _ in $(seq 1 50); do
        alive && break
        sleep 0.1
    done
    alive || die "pulseaudio started but does not answer on $SOCKET (see $AIM_PULSE_DIR/pulse.log)"
    say "server answers on $SOCKET"
fi

# 4. Sinks (also on a reused server, in case someone unloaded them).
sinks=$(pactl list short sinks)
if ! grep -q "\b$SINK\b" <<<"$sinks"; then
    say "loading 48 kHz float32 null sink $SINK"
    pactl load-module module-null-sink sink_name=$SINK rate=48000 format=float32le channels=2 \
        sink_properties=device.description=aim-loopback >/dev/null || die "cannot load the null sink"
fi
pactl set-default-sink $SINK || die "cannot set the default sink"
pactl set-default-source $SINK.monitor || die "cannot set the default source"
if ! grep -q "\b$READER\b" <<<"$sinks"; then
    say "loading the permanent low-latency reader of $SINK.monitor (module-loopback -> $READER)"
    pactl load-module module-null-sink sink_name=$READER rate=48000 format=float32le channels=2 \
        sink_properties=device.description=aim-reader >/dev/null || die "cannot load the reader sink"
    pactl load-module module-loopback source=$SINK.monitor sink=$READER latency_msec=20 \
        source_dont_move=true sink_dont_move=true >/dev/null || die "cannot load the monitor reader"
    say "settling ${SETTLE_S} s so the sink stops rendering ahead"
    sleep "$SETTLE_S"
fi

info=$(pactl info)
grep -q "Default Sink: $SINK$" <<<"$info" || die "default sink is not $SINK"
grep -q "Default Source: $SINK.monitor$" <<<"$info" || die "default source is not $SINK.monitor"
say "ready: default sink $SINK (48000 Hz float32), default source $SINK.monitor"
say "clients: PULSE_SERVER=unix:$SOCKET (already the default through client.conf.d)"
