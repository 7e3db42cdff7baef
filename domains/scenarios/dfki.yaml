# The DFKI outdoor test track (shared data, 0.1 m/cell) with the bottom lane of unknown state:
# terrain-blocked.tif is terrain.tif with cells x 273..435, y 314..331 made obstacles, all
# inside the rect below. "data:" paths are in the external data folder ($FILTERPLAN_DATA, else
# ../shared/data; filterplan.files.locate_data_path), found from a checkout or an installed wheel.
name: dfki-bottom-lane
description: DFKI test track, the bottom lane may be blocked (compare terrain-blocked.tif)
map: data:dfki_test_track/terrain.tif
classes: data:dfki_test_track/terrain_classes.txt
resolution: 0.1
margin: 15%
robots:
  rover: {kind: rover, start: [865, 285]}
  uav: {kind: uav, start: [865, 285], speed: 2.0, survey_time: 5.0}
goal: {robot: rover, at: [76, 71]}
uncertain:
  - {name: bottom-lane, rect: [270, 312, 440, 334], p_blocked: 0.5}
