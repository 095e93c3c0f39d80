# Breakfast Actions: cereals
name: cereals
ingredients: [cereal, milk]
utensils: [bowl, spoon]
substitutes: [plate]
average_time: 60
