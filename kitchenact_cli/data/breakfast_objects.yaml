# Breakfast Actions labels (mapping_bf.txt, `verb_object`) -> the objects each action touches.
#
# How `kitchenact import breakfast` uses this table (docs/breakfast.md explains it):
# - the counter starts empty; after every action an event lists every object on it;
# - an object the action touches is ADDed the first time it is touched, MOVEd after that;
#   every other object on the counter is UNCHANGED (nothing is ever put away: the labels
#   never say so);
# - `$container` is the container (one of `containers`) touched most recently before this
#   action, e.g. the cup the milk is poured into; `$container|cup` falls back to a cup when
#   no container has been touched yet; a `$container` that resolves to nothing is dropped;
# - SIL (background) touches nothing and gives no event.
# Object names follow the thesis' where they exist (bowl, cereal, chocolate, coffee, cup,
# glass, juice, milk, plate, spoon, sugar); the cocoa powder of chocolate milk is
# `chocolate`.
containers: [cup, glass, bowl, pan, plate]
labels:
  SIL: []
  # cereals
  pour_cereals: [cereal, bowl]
  pour_milk: [milk, $container]
  stir_cereals: [spoon, bowl]
  take_bowl: [bowl]
  # coffee
  pour_coffee: [coffee, cup]
  take_cup: [cup]
  spoon_sugar: [sugar, spoon, $container|cup]
  stir_coffee: [spoon, cup]
  pour_sugar: [sugar, $container|cup]
  # fried egg, scrambled egg, pancake
  pour_oil: [oil, pan]
  crack_egg: [egg, $container]
  add_saltnpepper: [salt, pepper, $container]
  fry_egg: [egg, pan]
  take_plate: [plate]
  put_egg2plate: [egg, spatula, pan, plate]
  take_eggs: [egg]
  butter_pan: [butter, pan]
  stir_egg: [egg, whisk, bowl]
  pour_egg2pan: [egg, bowl, pan]
  stirfry_egg: [egg, spatula, pan]
  spoon_flour: [flour, spoon, bowl]
  pour_flour: [flour, bowl]
  stir_dough: [whisk, bowl]
  pour_dough2pan: [bowl, pan]
  fry_pancake: [pan, spatula]
  put_pancake2plate: [spatula, pan, plate]
  # juice
  take_knife: [knife]
  cut_orange: [orange, knife]
  squeeze_orange: [orange, squeezer]
  pour_juice: [juice, squeezer, glass]
  take_glass: [glass]
  take_squeezer: [squeezer]
  # chocolate milk
  spoon_powder: [chocolate, spoon, $container|cup]
  stir_milk: [spoon, $container|cup]
  # fruit salad
  cut_fruit: [fruit, knife]
  put_fruit2bowl: [fruit, bowl]
  peel_fruit: [fruit, knife]
  stir_fruit: [spoon, bowl]
  # sandwich
  cut_bun: [bun, knife]
  smear_butter: [butter, knife, bun]
  take_topping: [topping]
  put_toppingOnTop: [topping, bun]
  put_bunTogether: [bun]
  take_butter: [butter]
  # tea
  add_teabag: [teabag, $container|cup]
  pour_water: [water, kettle, $container|cup]
  stir_tea: [spoon, $container|cup]
