# ads_bridge, the servo bridge to the cell's TwinCAT PLC over ADS (corhda_bridge, docs/bridge.md):
# what `ros2 launch corhda_bringup hardware.launch.py bridge:=ads` runs. The PLC's address and AMS net
# id are the cell's (hardware.launch.py's plc_address:= / ams_net_id:=; an address off loopback needs
# CORHDA_ALLOW_SUBNET=1); commissioning: docs/hardware.md.
/**:
  ros__parameters:
    robot: corhda
    axes: corhda                  # config/corhda_axes.yaml of corhda_bridge: checked at commissioning
    plc_address: 127.0.0.1
    ams_net_id: ""                # empty: <plc_address>.1.1
    mode: realtime                # the PLC's 1 ms task runs on its own
    use_sim_time: false
    publish_clock: false
    drain_timeout_s: 4.0          # the stop order within ros2 launch's 5 s before SIGTERM (docs/safety.md)
