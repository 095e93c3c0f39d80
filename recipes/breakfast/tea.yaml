# Breakfast Actions: tea
name: tea
ingredients: [teabag, water]
utensils: [cup, kettle, spoon]
substitutes: [glass]
average_time: 60
