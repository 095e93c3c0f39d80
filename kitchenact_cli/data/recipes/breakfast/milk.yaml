# Breakfast Actions: milk (chocolate milk; the cocoa powder is 'chocolate')
name: milk
ingredients: [chocolate, milk]
utensils: [cup, spoon]
substitutes: [glass]
average_time: 60
