# apes_arduino/arduino_bridge parameters.
port: /dev/ttyACM0        # the Arduino; prefer /dev/serial/by-id/usb-Arduino...; in simulation the harness's pty link
baud: 115200
retry_s: 0.2              # reopen attempts while the port is gone (reconnects well within 1 s)
ping_period_s: 0.2        # keep-alive for the firmware's 500 ms watchdog, and the round-trip measurement
telemetry_timeout_s: 0.5  # no telemetry for this long: diagnostics go to ERROR
