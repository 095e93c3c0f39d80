# Breakfast Actions: salat (fruit salad)
name: salat
ingredients: [fruit]
utensils: [knife, bowl, spoon]
substitutes: [plate]
average_time: 240
