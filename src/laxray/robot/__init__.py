"""The robot's door: the sensor model, the files a camera driver writes, and ``plan`` (one push
and its blade waypoints from a real frame)."""
