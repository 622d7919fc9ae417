"""Hardware-driver cores: `standin` is the stand-in arm/hand/camera driver (scripted contacts
and an operator-placed object) that shows what a real driver publishes."""
