# Breakfast Actions: scrambledegg
name: scrambledegg
ingredients: [egg, oil, salt, pepper]
utensils: [bowl, whisk, pan, spatula, plate]
substitutes: [butter]
average_time: 240
