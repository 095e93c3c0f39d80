# Breakfast Actions: friedegg
name: friedegg
ingredients: [egg, oil, salt, pepper]
utensils: [pan, spatula, plate]
substitutes: [butter]
average_time: 240
