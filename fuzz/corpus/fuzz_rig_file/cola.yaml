envrecon_rig: 1
scanner: {protocol: cola-b, host: 192.168.0.1, port: 2112, range_correction: range.yaml}
tilt: {port: /dev/ttyUSB1}
stations:
  - {name: s0}
