# The online Flow with its weights averaged (train.ema_epochs, issue 13: "find and fix what gives
# Flow its seed spread"): the dev ES of the last-iterate weights swung 28 -> 39 -> 36 -> 30 mm
# between consecutive stage-2 epochs (up to 170 mm in stage 1), so the selected checkpoint was a
# lucky draw. An exponential moving average with a time constant of two epochs, restarted at
# stage 2, is what is validated, selected and saved. Everything else is flow_online.yaml.
base: flow_online.yaml
name: flow_online_ema
train:
  ema_epochs: 2.0
