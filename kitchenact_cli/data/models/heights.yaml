# Height (mm) of each enrolled object above the counter, measured once with a ruler.
# `kitchenact run` reads the heights.yaml next to the model file (or --heights FILE) to
# place tall objects where they stand when a frame has no usable depth: the homography
# assumes flat objects. Objects not listed count as flat.
bowl: 62
cereal: 240
chocolate: 160
coffee: 153
cup: 95
glass: 110
juice: 238
milk: 231
plate: 17
spoon: 6
sugar: 150
