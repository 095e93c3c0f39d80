# Breakfast Actions: pancake
name: pancake
ingredients: [flour, egg, milk, oil]
utensils: [bowl, whisk, spoon, pan, spatula, plate]
substitutes: [butter]
average_time: 420
